"""The learned side's hyperparameter search (``flutter-bench search``): one protocol, a declared
budget, validation records only.

A search tunes one learner family (algorithm × observation) on one environment (a task id or
environment arguments). Each trial draws a point of the family's space
(:mod:`agents.learners.search_space`) with Optuna's TPE (``startup_trials`` random points
first), trains it for ``trial_timesteps`` with seed ``seed`` and evaluates it ``rungs`` times
on the protocol's selection records (``training_eval_episodes`` × ``training_eval_duration_s``
of :class:`~flutter_env.evaluation.runs.EvaluationProtocol` at the wing's design condition, seeds
from its ``training_eval_seed``: the validation range). After each rung but the last, Optuna's
median pruner may stop it (a trial below the median of the earlier trials at the same rung,
once ``pruner_startup`` trials have finished; a rung is its index k = 1 … ``rungs``, not the
step, whose count depends on each point's rollout size: :func:`rung_of`). A trial's score is its run's selected
checkpoint: the most surviving selection episodes, then the lowest rms δ of the survivors — the
rule of the classical laws' design choices (:mod:`benchmarks.studies.design_choice`) — then the longest
time survived.  A memory law's search (``history`` > 1) also searches its k, a residual law's
(``residual``, a classical base) its authority ε; ``history``/``authority`` are then the shipped
candidate's.  TPE and the pruner see the same order as one number, J = s + f / (n + 1) for
survival rate s, share of the episodes' time survived f and n episodes (one more survivor
always outweighs any f), so that trials none of whose episodes survives still rank.

Budget: trials stop being started once ``trials`` have been or the CPU time of the finished
ones (this process's CPU seconds, one torch and one BLAS thread) reaches ``budget_cpu_hours``;
``tuning.json`` records the candidates tried, CPU-hours, records and the chosen values.

Resumable without pickles.  The search's state is ``trials.jsonl`` (one JSON line per event: a
trial's start with its point, each rung, its end) and the trials' own run folders (the
project's exact-resume checkpoints).  A rerun rebuilds an in-memory Optuna study from the
finished trials (nothing of Optuna's is stored), continues an unfinished trial from its
checkpoint with the same point, and starts the next.  TPE is seeded per trial (``seed`` and the
trial's number), so the n-th point depends only on the trials before it: an interrupted and
resumed search draws the same points as an uninterrupted one.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from agents.controllers.augmented import HISTORY_MAX, RESIDUAL_BASES, Augmentation
from agents.learners.algorithms import get_algorithm
from agents.learners.callbacks import StopTraining, read_best
from agents.learners.checkpoint import has_checkpoint
from agents.learners.run_config import SHIPPED_CURRICULUM, TrainConfig, hyperparams_entry
from agents.learners.search_space import (
    SPACES,
    Param,
    active,
    apply_params,
    augmentation_params,
    base_entry,
    shipped_point,
    space_from_data,
    space_to_data,
)
from agents.learners.threads import single_threaded
from agents.learners.train import train
from benchmarks.studies.search_record import (
    FRESH_SEED,
    TRIALS,
    objective,
    rank_key,
    read_events,
    selection_check,
    trials_of,
    tuning_record,
)
from benchmarks.studies.search_record import append_event as _append
from flutter_env import ENV_ID
from flutter_env._validate import FlutterInputError, check_count, check_positive
from flutter_env.config import OBSERVATIONS, json_env_kwargs
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import (
    check_inside,
    check_version,
    finite_or_null,
    read_json,
    read_record,
    write_record,
    write_text,
)
from flutter_env.tasks import task as get_task


@dataclass(frozen=True)
class SearchConfig:
    """A search (module docstring), validated once; recorded as ``search.json``."""

    algo: str = field(default="ppo", metadata={"help": "learning algorithm", "choices": tuple(SPACES)})
    obs: str = field(default="partial", metadata={"help": "observation mode", "choices": OBSERVATIONS})
    task: str | None = field(default=None, metadata={"help": "a registered task id (its environment arguments)",
                                                     "none": "the paper wing's design point"})
    env_kwargs: dict = field(default_factory=dict, metadata={"cli": False})
    trials: int = field(default=24, metadata={"help": "candidates at most", "low": 1, "high": 1000})
    budget_cpu_hours: float = field(default=1.0, metadata={"help": "CPU time after which no trial starts",
                                                           "unit": "h", "high": 1000.0})
    trial_timesteps: int = field(default=2_000_000, metadata={"help": "environment steps a trial", "low": 1,
                                                              "high": 10**9})
    rungs: int = field(default=4, metadata={"help": "evaluations a trial (the pruner's points)", "low": 1,
                                            "high": 100})
    startup_trials: int = field(default=6, metadata={"help": "random candidates before TPE", "low": 1, "high": 1000})
    pruner_startup: int = field(default=3, metadata={"help": "finished trials before the pruner may stop one",
                                                     "low": 0, "high": 1000})
    n_envs: int | None = field(default=None, metadata={"help": "copies a trial", "low": 1, "high": 4096,
                                                       "none": "the algorithm's YAML"})
    eval_episodes: int = field(default=PROTOCOL.training_eval_episodes,
                               metadata={"help": "selection episodes of each evaluation", "low": 1, "high": 4096})
    eval_duration: float = field(default=PROTOCOL.training_eval_duration_s,
                                 metadata={"help": "length of a selection episode", "unit": "s", "high": 3600.0})
    seed: int = field(default=0, metadata={"help": "the sampler's and the trials' seed", "low": 0,
                                           "high": PROTOCOL.training_seeds[1] - 1})
    enqueue_shipped: bool = field(default=False, metadata={
        "help": "make the first candidate the algorithm's shipped (hand-set) hyperparameters and curriculum"})
    history: int = field(default=1, metadata={
        "help": "a memory law's search: its k is searched (2 to 8 unless --space says) and this is the shipped "
                "candidate's (1: a plain law)", "low": 1, "high": HISTORY_MAX})
    residual: str | None = field(default=None, metadata={
        "help": "a residual law's search on this classical law: its authority is searched (0.02 to 0.5 unless "
                "--space says)", "choices": tuple(RESIDUAL_BASES), "none": "none (a plain law)"})
    authority: float = field(default=0.25, metadata={
        "help": "the shipped candidate's residual authority", "high": 1.0, "unit": "fraction of the command scale"})
    space: tuple[Param, ...] = field(default=(), metadata={"cli": False})

    def __post_init__(self) -> None:
        get_algorithm(self.algo)
        if self.obs not in OBSERVATIONS:
            raise FlutterInputError(f"obs must be one of {', '.join(OBSERVATIONS)}, got {self.obs!r}")
        env = dict(get_task(self.task).kwargs) if self.task else {}
        env.update(self.env_kwargs or {})
        object.__setattr__(self, "env_kwargs", json_env_kwargs(env))
        for name, low, high in (("trials", 1, 1000), ("trial_timesteps", 1, 10**9), ("rungs", 1, 100),
                                ("startup_trials", 1, 1000), ("pruner_startup", 0, 1000), ("eval_episodes", 1, 4096)):
            if check_count(name, getattr(self, name), low) > high:
                raise FlutterInputError(f"{name} must be an integer in [{low}, {high}], got {getattr(self, name)!r}")
        if self.n_envs is not None and not 1 <= check_count("n_envs", self.n_envs) <= 4096:
            raise FlutterInputError(f"n_envs must be an integer in [1, 4096], got {self.n_envs!r}")
        if check_count("seed", self.seed, 0) >= PROTOCOL.training_seeds[1]:
            raise FlutterInputError(f"seed must be an integer in the training seed range "
                                    f"[0, {PROTOCOL.training_seeds[1]}), got {self.seed!r}")
        for name, high in (("budget_cpu_hours", 1000.0), ("eval_duration", 3600.0)):
            if check_positive(name, getattr(self, name)) > high:
                raise FlutterInputError(f"{name} must be in (0, {high:g}], got {getattr(self, name)!r}")
        if not isinstance(self.enqueue_shipped, bool):
            raise FlutterInputError(f"enqueue_shipped must be true or false, got {self.enqueue_shipped!r}")
        if self.trial_timesteps // self.rungs < 1:
            raise FlutterInputError(f"trial_timesteps {self.trial_timesteps} is fewer than rungs {self.rungs}")
        aug = Augmentation(history=self.history, residual=self.residual, authority=self.authority)
        space = self.space or SPACES[self.algo]
        object.__setattr__(self, "space", active(space_from_data(self.algo, {}, tuple(space)), self.draws_qbar,
                                                 self.augmentation_kind))
        if self.enqueue_shipped:  # fail now on a shipped value outside the space
            shipped_point(self.algo, self.space, SHIPPED_CURRICULUM, self.entry,
                          {"history": aug.history, "authority": aug.authority})
        TrainConfig(algo=self.algo, obs=self.obs, timesteps=self.trial_timesteps, n_envs=self.n_envs,
                    env_kwargs=self.env_kwargs, history=self.history, residual=self.residual,
                    authority=self.authority)  # fail now on a bad environment or a base of another observation

    @property
    def augmentation_kind(self) -> str | None:
        """"history" (a memory law's search), "residual" or None (a plain law's)."""
        return "residual" if self.residual is not None else ("history" if self.history > 1 else None)

    @property
    def entry(self) -> str:
        """The algorithm's YAML entry a run on this search's wing reads
        (:func:`agents.learners.run_config.hyperparams_entry`): the trials' base and the shipped point."""
        return hyperparams_entry(None, self.algo, self.env_kwargs)

    @property
    def draws_qbar(self) -> bool:
        """Whether the run draws its q̄ ratio (then the curriculum is searched)."""
        return isinstance(self.env_kwargs.get("qbar_ratio"), dict)

    @property
    def family(self) -> str:
        """``ALGO-OBS``, with ``-history`` or ``-residual-BASE`` for a memory or residual search."""
        kind = self.augmentation_kind
        return f"{self.algo}-{self.obs}" + ("" if kind is None else "-history" if kind == "history"
                                            else f"-residual-{self.residual}")

    def to_json(self) -> dict:
        d = json.loads(json.dumps(asdict(self), default=str))
        d["space"] = space_to_data(self.space)
        return d

    @classmethod
    def from_json(cls, d: dict) -> "SearchConfig":
        try:
            kw = {k: v for k, v in check_version(d, "search.json").items() if k not in ("schema_version",
                                                                                     "pruner_keys")}
            kw["space"] = space_from_data(kw["algo"], kw.get("space") or {}, ())
            return cls(**kw)
        except (KeyError, TypeError) as exc:
            raise FlutterInputError(f"search.json is damaged ({type(exc).__name__}: {exc})") from None

    def key(self) -> str:
        """What a rerun must match to continue the folder: everything but the budget."""
        d = {k: v for k, v in self.to_json().items() if k not in ("trials", "budget_cpu_hours")}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def trial_options(config: SearchConfig, params: dict, folder: Path) -> TrainConfig:
    """The training options of a trial's point: its YAML (written to ``folder``/hyperparams.yml)
    and curriculum."""
    import yaml

    hp = base_entry(config.algo, config.entry)
    if config.n_envs is not None:
        hp["n_envs"] = int(config.n_envs)
    hp, curriculum = apply_params(config.algo, hp, params)
    aug = {"history": config.history, "residual": config.residual, "authority": config.authority,
           **augmentation_params(params)[1]}
    hp["n_timesteps"] = float(config.trial_timesteps)
    path = folder / "hyperparams.yml"
    write_text(path, yaml.safe_dump({ENV_ID: hp}, sort_keys=True))
    every = max(config.trial_timesteps // config.rungs, 1)
    return TrainConfig(algo=config.algo, obs=config.obs, timesteps=config.trial_timesteps, seed=config.seed,
                       n_envs=config.n_envs, config=str(path), env_kwargs=config.env_kwargs, eval_every=every,
                       eval_episodes=config.eval_episodes, eval_duration=config.eval_duration,
                       checkpoint_every=every, curriculum=curriculum if config.draws_qbar else None, **aug)


#: how the pruner keys a trial's rungs, recorded in search.json ("step": the searches before the mend)
PRUNER_KEYS = "rung"


def write_settings(config: SearchConfig, out: Path) -> None:
    """The search's ``search.json``: its settings and the pruner's keys."""
    write_record(out / "search.json", {**config.to_json(), "pruner_keys": PRUNER_KEYS}, indent=2)


def rung_of(config: SearchConfig, step: int) -> int:
    """The rung k (1 … ``rungs``) of an evaluation at ``step``: round(step / (T // rungs)) for T
    ``trial_timesteps``.  The pruner compares trials at the same k: the evaluation steps of two
    points differ by their rollout sizes (n_envs × n_steps), and at raw steps it would compare a
    trial with only the earlier trials of the same rollout size."""
    return max(1, round(int(step) / max(config.trial_timesteps // config.rungs, 1)))


def _study(config: SearchConfig, finished: list[dict], number: int, key=None):
    """An in-memory study holding the finished trials, its sampler seeded for trial ``number``;
    their rungs keyed by ``key(step)`` (default :func:`rung_of`)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    key = key or (lambda step: rung_of(config, step))
    sampler = optuna.samplers.TPESampler(n_startup_trials=config.startup_trials, seed=config.seed * 100_003 + number,
                                         multivariate=True, constant_liar=False)
    pruner = optuna.pruners.MedianPruner(n_startup_trials=config.pruner_startup, n_warmup_steps=0)
    study = optuna.create_study(direction="maximize", sampler=sampler, pruner=pruner)
    dists = {p.name: p.distribution() for p in config.space}
    for t in finished:
        state = {"complete": optuna.trial.TrialState.COMPLETE, "pruned": optuna.trial.TrialState.PRUNED,
                 "failed": optuna.trial.TrialState.FAIL}[t["state"]]
        value = t.get("objective") if state == optuna.trial.TrialState.COMPLETE else None
        study.add_trial(optuna.trial.create_trial(
            params=t["params"], distributions={k: dists[k] for k in t["params"]}, state=state,
            value=value, intermediate_values={key(int(k)): float(v) for k, v in t["rungs"].items()}))
    return study


def _score(run: Path, episodes: int) -> dict:
    """A trial's score: its selected checkpoint's evaluation (best_score.json), or nothing."""
    sc = read_best(run / "best_score.json")
    if sc is None:
        return {"score": None, "survival_rate": 0.0, "objective": 0.0, "td_rms_delta_deg_per_mps": None,
                "td_rms_delta_rate_deg_s_per_mps": None, "best_step": None}
    row = read_record(run / "best_score.json")["evaluation"]
    return {"score": list(sc), "survival_rate": row["survival_rate"], "objective": objective(row, episodes),
            "td_rms_delta_deg_per_mps": row["td_rms_delta_deg_per_mps"],
            "td_rms_delta_rate_deg_s_per_mps": row["td_rms_delta_rate_deg_s_per_mps"], "best_step": row["timesteps"]}


def _run_trial(config: SearchConfig, out: Path, number: int, params: dict, trial, cpu_before: float,
               progress: bool) -> dict:
    """Train one trial (resuming its checkpoint where it has one), reporting each rung to
    ``trial`` and stopping it where the pruner says; returns its end event."""
    folder = out / "trials" / f"{number:04d}"
    run = folder / "run"
    folder.mkdir(parents=True, exist_ok=True)
    check_inside(folder, "hyperparams.yml", "run")
    options = trial_options(config, params, folder)
    cpu0 = time.process_time()
    wall0 = time.time()
    pruned = []

    def on_evaluation(row: dict) -> None:
        step = int(row["timesteps"])
        cpu = cpu_before + time.process_time() - cpu0
        value = objective(row, config.eval_episodes)
        _append(out, {"trial": number, "event": "rung", "step": step, "survival_rate": row["survival_rate"],
                      "time_fraction": row["time_fraction"], "objective": value,
                      "td_rms_delta_deg_per_mps": row["td_rms_delta_deg_per_mps"], "cpu_s": cpu})
        trial.report(value, rung_of(config, step))
        if step < config.trial_timesteps and trial.should_prune():
            pruned.append(step)
            raise StopTraining()

    with single_threaded():
        if has_checkpoint(run) and (run / "config.json").is_file():
            path = run / "evaluations.jsonl"
            for line in (path.read_text().splitlines() if path.is_file() else []):
                row = json.loads(line)
                trial.report(objective(row, config.eval_episodes), rung_of(config, int(row["timesteps"])))
            summary = train(resume=run, progress=progress, on_evaluation=on_evaluation)
        else:
            summary = train(options, out=run, progress=progress, force=True, on_evaluation=on_evaluation)
    if summary.get("signal"):
        raise KeyboardInterrupt(f"search interrupted ({summary['signal']}) in trial {number}: its checkpoint is "
                                f"kept; rerun the same command to continue")
    state = "pruned" if pruned else ("complete" if not summary.get("interrupted") else "failed")
    return {"trial": number, "event": "end", "state": state, "cpu_s": cpu_before + time.process_time() - cpu0,
            "wall_s": time.time() - wall0, **_score(run, config.eval_episodes)}


def _check_folder(config: SearchConfig, out: Path) -> None:
    """A folder is new, or a search of the same configuration (budget aside)."""
    if out.exists() and not out.is_dir():
        raise FlutterInputError(f"--out {out} is a file, not a folder")
    check_inside(out, "search.json", TRIALS, "trials", "tuning.json")
    rec = out / "search.json"
    if rec.is_file():
        try:
            settings = read_json(rec)
            old = SearchConfig.from_json(settings)
        except ValueError:
            raise FlutterInputError(f"{rec} is not JSON; the search folder is damaged") from None
        if settings.get("pruner_keys") != PRUNER_KEYS and (out / TRIALS).is_file():
            raise FlutterInputError(f"--out {out} holds a search run with the pruner keyed by evaluation step (before "
                                    "the mend); continue it in a new folder with --keep-from")
        if old.key() != config.key():
            diff = [k for k, v in config.to_json().items() if old.to_json().get(k) != v
                    and k not in ("trials", "budget_cpu_hours")]
            raise FlutterInputError(f"--out {out} holds a search with other settings ({', '.join(diff)}); use a new "
                                    "folder")
    elif out.is_dir() and any(out.iterdir()):
        raise FlutterInputError(f"--out {out} is not empty and holds no search.json: use a new folder")


def run_search(config: SearchConfig, out: str | Path, progress: bool = True) -> dict:
    """The search of ``config`` in ``out`` (module docstring), resumed where the folder holds
    one; returns its ``tuning.json`` record."""
    from tqdm import tqdm

    try:  # the 'search' extra: named before anything is written
        import optuna  # noqa: F401
    except ImportError:
        raise FlutterInputError("flutter-bench search needs Optuna: pip install -e \".[search]\" (the 'search' "
                                "extra)") from None
    out = Path(out)
    _check_folder(config, out)
    out.mkdir(parents=True, exist_ok=True)
    write_settings(config, out)
    started = time.time()
    trials = trials_of(read_events(out))
    trained = False
    bar = tqdm(total=config.trials, initial=sum(t["state"] != "running" for t in trials.values()),
               desc=f"search {config.family}", unit="trial", disable=not progress)
    while True:
        finished = [t for t in trials.values() if t["state"] != "running"]
        spent = sum(t["cpu_s"] for t in finished)
        running = [t for t in trials.values() if t["state"] == "running"]
        if not running and (len(trials) >= config.trials or spent >= config.budget_cpu_hours * 3600):
            break
        number = running[0]["number"] if running else len(trials)
        study = _study(config, sorted(finished, key=lambda t: t["number"]), number)
        if running:
            study.enqueue_trial(running[0]["params"])
        elif number == 0 and config.enqueue_shipped:
            study.enqueue_trial(shipped_point(config.algo, config.space, SHIPPED_CURRICULUM, config.entry,
                                              {"history": config.history, "authority": config.authority}))
        trial = study.ask({p.name: p.distribution() for p in config.space})
        params = dict(trial.params)
        if not running:
            _append(out, {"trial": number, "event": "start", "params": params})
        end = _run_trial(config, out, number, params, trial, running[0]["cpu_s"] if running else 0.0, False)
        trained = True
        _append(out, end)
        trials = trials_of(read_events(out))
        bar.update(1)
        bar.set_postfix(best=f"{max((t.get('objective') or 0) for t in trials.values()):.3f}")
    bar.close()
    wall = time.time() - started
    if (out / "tuning.json").is_file() and not trained:  # nothing ran: the last session's wall stands
        wall = read_record(out / "tuning.json").get("budget", {}).get("this_session_wall_s", wall)
    record = tuning_record(config, out, wall)
    write_text(out / "tuning.json", json.dumps(finite_or_null(record), indent=2, allow_nan=False) + "\n")
    return record


__all__ = ["FRESH_SEED", "SearchConfig", "base_entry", "rank_key", "read_events", "run_search", "selection_check",
           "trials_of", "tuning_record"]
