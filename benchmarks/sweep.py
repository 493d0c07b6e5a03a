"""Seed sweeps: train every (algorithm, observation, seed), judge every policy and the
classical laws on the held-out test split, aggregate with honest statistics
(``flutter-bench sweep``).

Training runs on the train split: Mach drawn per episode from {0.7, 0.9} (the wing's
tabulated Mach numbers: a new Mach number costs a doublet-lattice solve of seconds, so a
continuous Mach range is not drawn per episode; Mach 0.8 in the test split then tests
interpolation) and the q̄ ratio from 1.0–2.0 × q̄_F, 1 m/s of gust, the actuator as evaluated.  The test split
is a versioned data file (``benchmarks/test_split.json``, checked by :func:`load_split`):
conditions inside and outside those ranges, each run on the same gust records for every
law.  The classical laws are designed at each condition's Mach number (1.5 × q̄_F; a
gain-scheduled law) on its nominal actuator and sensors and frozen: the actuator and sensor
conditions of the split meet the same frozen law, as a learned law's do.

Layout of ``--out``: ``runs/<algo>-<obs>-seed<s>/`` (the training run folders; a finished run
is not rerun, an interrupted one resumes from its checkpoint), ``evaluations/<law>.json``
(one per policy, classical law and oracle-redesign row, written atomically, reused when
present), and ``aggregate.json`` + ``report.md`` + ``profile.png``.

The verdict (:mod:`benchmarks.verdict`): every condition in every aggregate, mean and IQM with
hierarchical-bootstrap intervals over seeds and gust records, P(improvement) with its interval,
and per-condition paired tests with Holm's correction.  ``--policies`` judges registered
learned laws without training (:func:`judge_policies`).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Sequence

from agents.controllers.learned import load_learned
from agents.controllers.registry import check_controller, is_learned, make_controller
from agents.learners.algorithms import get_algorithm
from agents.learners.callbacks import read_best
from agents.learners.checkpoint import atomic_dir, has_checkpoint
from agents.learners.run_config import CHECKPOINT_EVERY
from agents.learners.train import train
from benchmarks.executors import single_threaded
from benchmarks.verdict import ORACLE, aggregate, profile_figure, verdict_report
from flutter_env._validate import FlutterInputError
from flutter_env.config import ACTUATOR_DRAWS, OBSERVATIONS, EnvConfig
from flutter_env.engine import Cell, run_batch, summarise
from flutter_env.evaluation import PROTOCOL
from flutter_env.files import write_text
from flutter_env.tasks import ENVELOPE, FAULT_ARGS, FAULTS
from flutter_env.wings import get_wing

SPLIT_PATH = Path(__file__).resolve().parent / "test_split.json"
SPLIT_VERSIONS = (1, 2, 3)
CLASSICAL = {"partial": ("lqr-partial", "h2-gust", "hinf-sensors", "lqg-gust"),
             "full": ("lqr-partial", "lqr-full", "h2-gust", "hinf-sensors", "lqg-gust"),
             "sensors": ("lqg-sensors", "hinf-sensors", "lqg-gust")}
#: the observation each classical law reads
LAW_OBSERVATION = {"lqr-partial": "partial", "lqr-full": "full", "h2-gust": "partial", "lqg-sensors": "sensors",
                   "hinf-sensors": "sensors", "lqg-gust": "sensors"}
#: the laws whose design reads the environment's actuator or sensors: shown redesigned per test
#: condition as labelled "oracle redesign" rows (never their score)
ORACLE_LAWS = ("hinf-sensors", "lqg-gust", "h2-gust")
#: the train split and its domain randomisation (``--randomise``): the envelope task's
#: (:data:`flutter_env.tasks.ENVELOPE`, :data:`flutter_env.tasks.FAULTS`)
TRAIN_SPLIT = ENVELOPE
RANDOMISE = FAULTS
RANDOMISE_ARGS = FAULT_ARGS


class SweepInterrupted(KeyboardInterrupt):
    """A signal stopped a training of the sweep: the sweep stops too (``signal``: its name)."""

    def __init__(self, signal: str, message: str):
        super().__init__(message)
        self.signal = signal


def train_split(qbar: tuple[float, float] | None = None, randomise: dict | Sequence[str] | None = None) -> dict:
    """The train split's environment arguments: :data:`TRAIN_SPLIT`, its q̄ ratio range
    replaced by ``qbar``, and domain randomisation of each name in ``randomise``
    (authority, lag, noise: :data:`RANDOMISE`'s range, or a mapping name -> (low, high))."""
    env = dict(TRAIN_SPLIT)
    if qbar is not None:
        env["qbar_ratio"] = {"uniform": [float(qbar[0]), float(qbar[1])]}
    items = dict(randomise) if isinstance(randomise, dict) else {n: None for n in (randomise or ())}
    for name, rng in items.items():
        if name not in RANDOMISE:
            raise FlutterInputError(f"randomise: unknown name {name!r}; valid: {', '.join(RANDOMISE)}")
        lo, hi = RANDOMISE[name] if rng is None else rng
        env[RANDOMISE_ARGS[name]] = {"uniform": [float(lo), float(hi)]}

    EnvConfig.from_kwargs(**{k: v for k, v in env.items()})  # fail now on a bad range
    return env


def load_split(path: str | Path = SPLIT_PATH) -> dict:
    """The test split, checked against its schema (versions 1-3 share it; 3 raised the episodes
    to the protocol's 100; 2 gives the
    reduced-authority condition as ``authority`` instead of smaller ``limits``, so that a
    learned law's action asks for the same deflection): a clear error names what is wrong."""
    p = Path(path)
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise FlutterInputError(f"test split {p}: cannot read it as JSON ({exc})") from None
    if not isinstance(d, dict) or d.get("version") not in SPLIT_VERSIONS:
        got = d.get("version") if isinstance(d, dict) else d
        raise FlutterInputError(f"test split {p}: 'version' must be 1, 2 or 3, got {got!r}")
    for key, kind in (("episodes", int), ("duration_s", (int, float)), ("seed", int), ("conditions", list)):
        if not isinstance(d.get(key), kind) or isinstance(d.get(key), bool):
            raise FlutterInputError(f"test split {p}: {key!r} must be {getattr(kind, '__name__', 'a number')}, "
                                    f"got {d.get(key)!r}")
    if d["episodes"] < 1 or d["duration_s"] <= 0 or not d["conditions"]:
        raise FlutterInputError(f"test split {p}: episodes >= 1, duration_s > 0 and at least one condition needed")
    names = set()
    for i, c in enumerate(d["conditions"]):
        where = f"test split {p}, condition {i}"
        if not isinstance(c, dict) or set(c) - {"name", "mach", "qbar_ratio", "gust_intensity", "env"}:
            raise FlutterInputError(f"{where}: keys must be name, mach, qbar_ratio, gust_intensity, env; got {c!r}")
        if not 0 < float(c.get("mach", -1)) < 1:
            raise FlutterInputError(f"{where}: mach must lie in (0, 1), got {c.get('mach')!r}")
        if not 0 < float(c.get("qbar_ratio", -1)) <= 50:
            raise FlutterInputError(f"{where}: qbar_ratio must lie in (0, 50], got {c.get('qbar_ratio')!r}")
        if not float(c.get("gust_intensity", -1)) >= 0:
            raise FlutterInputError(f"{where}: gust_intensity must be >= 0 m/s, got {c.get('gust_intensity')!r}")
        if c.get("name") in names or not c.get("name"):
            raise FlutterInputError(f"{where}: each condition needs a unique name, got {c.get('name')!r}")
        names.add(c["name"])
        if not isinstance(c.get("env", {}), dict):
            raise FlutterInputError(f"{where}: env must be a mapping of environment arguments")
    return d


def condition_kwargs(c: dict, observation: str) -> dict:
    """Environment arguments of one test condition for a law reading ``observation``."""
    env = {k: (tuple(v) if isinstance(v, list) else v) for k, v in (c.get("env") or {}).items()}
    return {"mach": float(c["mach"]), "qbar_ratio": float(c["qbar_ratio"]),
            "gust_intensity": float(c["gust_intensity"]), "observation": observation, **env}


def evaluate_on_split(policy, observation: str, split: dict, wing: str = "newsom",
                      episodes: int | None = None, duration: float | None = None, progress: bool = False,
                      oracle: bool = False) -> dict:
    """Survival and rms δ, δ̇ per m/s of one law at every condition of the split, through the
    engine: one batch per Mach number (and per set of other environment arguments) holding
    every condition's episodes, the law designed (bound) once on that Mach number's nominal
    environment and frozen, each condition's actuator and sensors per copy.  A classical law
    is given as its name (designed at each Mach number's design point).  ``oracle``: the law
    redesigned on each condition's own environment (actuator and sensors as its nominal), one
    batch a condition: the "oracle redesign" row."""
    if oracle:
        return _oracle_on_split(policy, observation, split, wing, episodes, duration)

    E = int(episodes or split["episodes"])
    D = float(duration or split["duration_s"])
    groups: dict[tuple, list[int]] = {}
    for j, c in enumerate(split["conditions"]):
        kw = {"wing": wing, **condition_kwargs(c, observation)}
        EnvConfig.from_kwargs(**kw)  # a bad condition fails here, named
        other = {k: v for k, v in (c.get("env") or {}).items() if k not in ACTUATOR_DRAWS}
        groups.setdefault((float(c["mach"]), json.dumps(other, sort_keys=True)), []).append(j)
    rows: list[dict | None] = [None] * len(split["conditions"])
    for (mach, other), idx in groups.items():
        law = make_controller(policy, get_wing(wing), mach) if isinstance(policy, str) else policy
        conds = [split["conditions"][j] for j in idx]
        extra = {k: (tuple(v) if isinstance(v, list) else v) for k, v in json.loads(other).items()}
        cfg = EnvConfig.from_kwargs(wing=wing, mach=mach, observation=observation,
                                    qbar_ratio=float(conds[0]["qbar_ratio"]), **extra)
        cells = [Cell(float(c["qbar_ratio"]), float(c["gust_intensity"]),
                      **{k: (float(c["env"][k]) if k in (c.get("env") or {}) else None) for k in ACTUATOR_DRAWS})
                 for c in conds]
        eps, _ = run_batch(law, cfg, cells, E, D, int(split["seed"]))
        for j, c, ep in zip(idx, conds, eps):
            rows[j] = _split_row(c, ep)
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows}


def _split_row(c: dict, ep) -> dict:

    r = summarise(ep)
    return {"condition": c["name"], "survival_rate": r.survival_rate,
            "td_rms_delta_deg_per_mps": r.td_rms_delta_deg_per_mps,
            "td_rms_delta_rate_deg_s_per_mps": r.td_rms_delta_rate_deg_s_per_mps,
            "limit_fraction": r.limit_fraction, "episode_data": ep.to_json()}


def _oracle_on_split(name: str, observation: str, split: dict, wing: str, episodes, duration) -> dict:
    """:func:`evaluate_on_split` with the classical law ``name`` redesigned on each condition's
    own environment (its actuator and sensors as nominal), one batch a condition."""

    E = int(episodes or split["episodes"])
    D = float(duration or split["duration_s"])
    rows = []
    for c in split["conditions"]:
        cfg = EnvConfig.from_kwargs(wing=wing, **condition_kwargs(c, observation))
        law = make_controller(name, get_wing(wing), float(c["mach"]))
        eps, _ = run_batch(law, cfg, [Cell(float(c["qbar_ratio"]), float(c["gust_intensity"]))], E, D,
                           int(split["seed"]))
        rows.append(_split_row(c, eps[0]))
    return {"observation": observation, "episodes": E, "duration_s": D, "rows": rows, "oracle_redesign": True}


def run_finished(run: str | Path) -> bool:
    """Whether a run folder holds a finished (not interrupted) training."""
    summary = Path(run) / "summary.json"
    return summary.is_file() and not json.loads(summary.read_text()).get("interrupted")


def check_run_matches(run: Path, job: dict) -> None:
    """A run folder found on disk is finished or resumed only where its recorded configuration
    is the job's (algorithm, observation, seed, budget, copies, environment, evaluation cadence,
    curriculum); otherwise a one-line error names the difference (never a silent reuse)."""
    try:
        cfg = json.loads((run / "config.json").read_text())
    except (OSError, ValueError) as exc:
        raise FlutterInputError(f"{run}/config.json is unreadable ({exc}); remove the run folder") from None

    def canon(v):
        return json.loads(json.dumps(v, default=str))

    want = {"algo": job["algo"], "obs": job["obs"], "seed": job["seed"],
            "env": canon({**job["env"], "observation": job["obs"]}), "eval every": job["eval_every"],
            "curriculum": canon(job.get("curriculum"))}
    have = {"algo": cfg.get("algo"), "obs": cfg.get("obs"), "seed": cfg.get("seed"),
            "env": canon(cfg.get("env_kwargs")), "eval every": (cfg.get("eval") or {}).get("every"),
            "curriculum": canon(cfg.get("curriculum"))}
    if job.get("timesteps") is not None:
        want["timesteps"], have["timesteps"] = int(job["timesteps"]), cfg.get("timesteps")
    if job.get("n_envs") is not None:
        want["n_envs"], have["n_envs"] = int(job["n_envs"]), cfg.get("n_envs")
    diff = [f"{k} {have[k]!r} (this sweep: {want[k]!r})" for k in want if have[k] != want[k]]
    if diff:
        raise FlutterInputError(f"{run} was trained with other settings: {'; '.join(diff)}; use a new --out "
                                "folder or remove the run")


def _train_one(job: dict, progress: bool = False, on_checkpoint=None) -> dict:
    """One training run of the sweep (a task for an executor, or a Ray Tune trial's body):
    resume it where it has a checkpoint, skip it where it has finished.  ``on_checkpoint(step)``
    is called after each checkpoint is on disk."""

    run = Path(job["run"])
    if run_finished(run) or has_checkpoint(run):
        check_run_matches(run, job)
    if run_finished(run):
        return {"run": str(run), "skipped": True}
    if has_checkpoint(run):
        return train(resume=run, progress=progress, on_checkpoint=on_checkpoint)
    return train(algo=job["algo"], obs=job["obs"], timesteps=job["timesteps"], seed=job["seed"], n_envs=job["n_envs"],
                 out=run, env_kwargs=job["env"], eval_every=job["eval_every"], progress=progress, force=run.exists(),
                 checkpoint_every=job.get("checkpoint_every", CHECKPOINT_EVERY), on_checkpoint=on_checkpoint,
                 curriculum=job.get("curriculum"), _stop_at=job.get("_stop_at"))


def evaluation_job(out: Path, name: str, kind: str, obs: str, split: dict, episodes, duration,
                   law: str | None = None) -> dict:
    """The job of one law's split evaluation: ``kind`` 'run' (a sweep run's best/), 'policy' (a
    registered learned law), 'classical', 'oracle' (a classical law redesigned per condition) or
    'submission' (the controller name ``law``, shown as ``name``)."""
    slug = name.replace(ORACLE, ".oracle")
    return {"path": str(Path(out) / "evaluations" / f"{slug}.json"), "run": str(Path(out) / "runs" / name),
            "name": name, "kind": kind, "obs": obs, "split": split, "episodes": episodes, "duration": duration,
            "law": law}


def check_reusable(ev: dict, job: dict, path: Path) -> None:
    """An evaluation found on disk is reused only where it was made with the job's settings
    (observation, episodes, duration, the split's conditions and first seed); otherwise a
    one-line error names the difference (never a silent reuse)."""
    split = job["split"]
    want = {"observation": job["obs"], "episodes": int(job["episodes"] or split["episodes"]),
            "duration_s": float(job["duration"] or split["duration_s"]),
            "conditions": [c["name"] for c in split["conditions"]], "seed": int(split["seed"])}
    rows = ev.get("rows") or []
    have = {"observation": ev.get("observation"), "episodes": ev.get("episodes"), "duration_s": ev.get("duration_s"),
            "conditions": [r.get("condition") for r in rows],
            "seed": (rows[0].get("episode_data") or {}).get("seed") if rows else None}
    diff = [f"{k} {have[k]!r} (this run: {want[k]!r})" for k in want if have[k] != want[k]]
    if diff:
        raise FlutterInputError(f"{path} was made with other settings: {'; '.join(diff)}; use a new --out folder "
                                "or remove the file")


def _evaluate_one(job: dict) -> dict:
    """One law's evaluation on the split (a task for an executor), written atomically."""

    path = Path(job["path"])
    if path.is_file():
        ev = json.loads(path.read_text())
        check_reusable(ev, job, path)
        return ev

    with single_threaded():  # the same numbers whichever executor runs the job
        if job["kind"] == "run":
            policy = load_learned(job["run"], job["name"])  # best/, else final/ (a curriculum that never widened)
        else:
            policy = job.get("law") or job["name"].replace(ORACLE, "")
        ev = evaluate_on_split(policy, job["obs"], job["split"], episodes=job["episodes"], duration=job["duration"],
                               oracle=job["kind"] == "oracle")
    write_text(path, json.dumps(ev, indent=2))
    return ev


def training_jobs(algos: Sequence[str], observations: Sequence[str], seeds: int, out: str | Path,
                  timesteps: int | dict | None = None, n_envs: int | None = None, train_env: dict | None = None,
                  eval_every: int = PROTOCOL.training_eval_every, checkpoint_every: int = CHECKPOINT_EVERY,
                  pairs: Sequence[tuple[str, str]] | None = None,
                  curriculum: dict | None = None) -> tuple[dict[str, list[str]], list[dict]]:
    """The sweep's families (name -> run names) and one job a training run: every algorithm ×
    observation, or the (algorithm, observation) ``pairs`` when given.  ``timesteps``: one
    budget, or one per algorithm ({algo: steps}; an algorithm not named trains its YAML's).
    ``curriculum``: every run's (:func:`agents.learners.train.train`)."""
    env = dict(TRAIN_SPLIT if train_env is None else train_env)
    families: dict[str, list[str]] = {}
    jobs = []
    for a, o in (pairs if pairs is not None else [(a, o) for a in algos for o in observations]):
        steps = timesteps.get(a) if isinstance(timesteps, dict) else timesteps
        fam = f"{a}-{o}"
        families[fam] = []
        for s in range(seeds):
            name = f"{fam}-seed{s}"
            families[fam].append(name)
            jobs.append({"run": str(Path(out) / "runs" / name), "algo": a, "obs": o, "seed": s,
                         "timesteps": steps, "n_envs": n_envs, "env": env, "eval_every": eval_every,
                         "checkpoint_every": checkpoint_every, "curriculum": curriculum})
    return families, jobs


def run_sweep(algos: Sequence[str], observations: Sequence[str], seeds: int, out: str | Path,
              timesteps: int | dict | None = None, n_envs: int | None = None, split_path: str | Path = SPLIT_PATH,
              episodes: int | None = None, duration: float | None = None,
              eval_every: int = PROTOCOL.training_eval_every, progress: bool = True, n_resamples: int = 2000,
              train_env: dict | None = None,
              executor=None, trainer=None, checkpoint_every: int = CHECKPOINT_EVERY,
              pairs: Sequence[tuple[str, str]] | None = None, curriculum: dict | None = None) -> dict:
    """The whole sweep (module docstring); returns the aggregate.  ``executor``: where the
    trainings and evaluations run (:mod:`benchmarks.executors`: local processes, or Ray tasks
    with ``--backend ray``); default: one at a time in this process, with progress bars.
    ``trainer``: where the trainings run instead, when given (an object whose ``run(jobs)``
    returns the failed (run, error) pairs: :class:`benchmarks.tuning.TuneTrainings`, Ray Tune
    trials)."""

    if pairs is not None:
        pairs = [(str(a), str(o)) for a, o in pairs]
        algos = list(dict.fromkeys(a for a, _ in pairs))
        observations = list(dict.fromkeys(o for _, o in pairs))
    for a in algos:
        get_algorithm(a)
    if isinstance(timesteps, dict):
        for a, n in timesteps.items():
            get_algorithm(a)
            if isinstance(n, bool) or not isinstance(n, int) or n < 1:
                raise FlutterInputError(f"timesteps for {a} must be an integer >= 1, got {n!r}")
    for o in observations:
        if o not in OBSERVATIONS:
            raise FlutterInputError(f"unknown observation {o!r}; valid: {', '.join(OBSERVATIONS)}")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise FlutterInputError(f"seeds must be an integer >= 1, got {seeds!r}")
    split = load_split(split_path)
    out = Path(out)
    families, jobs = training_jobs(algos, observations, seeds, out, timesteps, n_envs, train_env, eval_every,
                                   checkpoint_every, pairs, curriculum)
    if trainer is not None:
        errors = trainer.run(jobs)
        if errors:
            raise FlutterInputError("training failed: " + "; ".join(f"{r}: {e.splitlines()[0]}" for r, e in errors))
    elif executor is None:
        for job in jobs:
            summary = _train_one(job, progress)
            if summary.get("signal"):  # Ctrl-C or SIGTERM stops the sweep, not just this training
                raise SweepInterrupted(summary["signal"], f"interrupted ({summary['signal']}) in {job['run']}: its "
                                       "checkpoint is kept; rerun the same command to resume the sweep")
    else:
        errors = [(item["run"], err) for item, _, err in executor.map(_train_one, jobs) if err is not None]
        if errors:
            raise FlutterInputError("training failed: " + "; ".join(f"{r}: {e.splitlines()[0]}" for r, e in errors))
    classical = sorted({c for o in observations for c in CLASSICAL[o]})
    laws = [(Path(j["run"]).name, "run", j["obs"]) for j in jobs]
    agg = judge(out, laws, families, classical, split, split_path, episodes, duration, executor, n_resamples)
    evaluations = agg.pop("_evaluations")
    agg["median_seed"] = median_seeds(out, families)
    write_text(out / "aggregate.json", json.dumps(agg, indent=2, default=float))
    write_text(out / "report.md", sweep_report(agg, evaluations))
    profile_figure(agg, out / "profile.png")
    return agg


def judge(out: Path, laws: list[tuple], families: dict[str, list[str]], classical: Sequence[str],
          split: dict, split_path, episodes, duration, executor, n_resamples: int) -> dict:
    """Evaluate the learned ``laws`` ((name, kind, observation[, controller name])), the ``classical`` laws and their
    oracle-redesign rows on the split (each written to ``out/evaluations/``, reused when
    present) and aggregate (:func:`benchmarks.verdict.aggregate`); the evaluations ride along
    under ``_evaluations``."""
    laws = list(laws) + [(c, "classical", LAW_OBSERVATION[c]) for c in classical]
    laws += [(c + ORACLE, "oracle", LAW_OBSERVATION[c]) for c in classical if c in ORACLE_LAWS]
    ev_jobs = [evaluation_job(out, *law[:3], split, episodes, duration, *law[3:]) for law in laws]
    evaluations: dict = {}
    n = len(ev_jobs)
    started = time.perf_counter()

    def said(k: int, name: str, what: str) -> None:
        print(f"  evaluation [{k}/{n}] {name}: {what} ({time.perf_counter() - started:.0f} s)", file=sys.stderr,
              flush=True)

    print(f"judging {n} laws on the split ({len(split['conditions'])} conditions); each line is one law",
          file=sys.stderr, flush=True)
    if executor is None:
        for k, job in enumerate(ev_jobs, 1):
            reused = Path(job["path"]).is_file()
            said(k, job["name"], "reusing its evaluation on disk" if reused else "running")
            evaluations[job["name"]] = _evaluate_one(job)
    else:
        for k, (item, ev, err) in enumerate(executor.map(_evaluate_one, ev_jobs), 1):
            if err is not None:
                raise FlutterInputError(f"evaluation of {item['name']} failed: {err.splitlines()[0]}")
            said(k, item["name"], "done")
            evaluations[item["name"]] = ev
        evaluations = {job["name"]: evaluations[job["name"]] for job in ev_jobs}
    agg = aggregate(evaluations, families, classical, split, n_resamples=n_resamples)
    shown = "benchmarks/test_split.json" if Path(split_path).resolve() == SPLIT_PATH else str(split_path)

    agg["split"] = {"path": shown, "version": split["version"], "seed": split["seed"],
                    "seed_range": PROTOCOL.seed_range(split["seed"], int(episodes or split["episodes"]))}
    agg["_evaluations"] = evaluations
    return agg


def judge_policies(policies: Sequence[str], out: str | Path, split_path: str | Path = SPLIT_PATH,
                   episodes: int | None = None, duration: float | None = None, executor=None,
                   n_resamples: int = 2000) -> dict:
    """The verdict for registered learned laws (each a family of one seed: intervals over records
    only) against every classical law of their observations, no training
    (``flutter-bench sweep --policies``)."""

    for p in policies:
        check_controller(p)
        if not is_learned(p):
            raise FlutterInputError(f"--policies takes learned laws, got the classical {p!r}")
    split = load_split(split_path)
    out = Path(out)
    obs = {p: make_controller(p, get_wing("newsom"), 0.9).observation for p in policies}
    classical = sorted({c for o in obs.values() for c in CLASSICAL[o]})
    agg = judge(out, [(p, "policy", obs[p]) for p in policies], {p: [p] for p in policies}, classical, split,
                split_path, episodes, duration, executor, n_resamples)
    evaluations = agg.pop("_evaluations")
    write_text(out / "aggregate.json", json.dumps(agg, indent=2, default=float))
    write_text(out / "report.md", sweep_report(agg, evaluations))
    profile_figure(agg, out / "profile.png")
    return agg


def validation_score(run: str | Path) -> tuple:
    """A run's validation score: its best periodic evaluation on the train split's own
    conditions (``best_score.json``: survival, then -rms δ), then that evaluation's mean return;
    the test split plays no part."""
    import math


    path = Path(run) / "best_score.json"
    sc = read_best(path)
    if sc is None:
        return (-math.inf, -math.inf, -math.inf)
    return sc + (float(json.loads(path.read_text())["evaluation"].get("mean_return", -math.inf)),)


def median_seeds(out: str | Path, families: dict[str, list[str]]) -> dict:
    """Each family's median seed by :func:`validation_score` (the lower median for an even
    number of seeds): the run a family's shipped name points at."""
    out = Path(out)
    res = {}
    for fam, runs in families.items():
        score = {r: validation_score(out / "runs" / r) for r in runs}
        ranked = sorted(runs, key=lambda r: (score[r], r))
        pick = ranked[(len(ranked) - 1) // 2]
        res[fam] = {"run": pick, "ranking_by_validation": ranked,
                    "validation_score": [None if abs(v) == float("inf") else v for v in score[pick]]}
    return res


def promote(out: str | Path, family: str, target: str | Path) -> dict:
    """Copy a family's median seed (:func:`median_seeds`) as a policy folder ``target`` (written
    under a temporary name, then renamed), its config.json carrying where it came from."""
    import shutil


    out = Path(out)
    agg_path = out / "aggregate.json"
    if not agg_path.is_file():
        raise FlutterInputError(f"--sweep {out}: no aggregate.json (run the sweep to its end first)")
    agg = json.loads(agg_path.read_text())
    med = agg.get("median_seed") or median_seeds(out, {f: e["runs"] for f, e in agg["families"].items()})
    if family not in med:
        raise FlutterInputError(f"--family {family!r} is not in {out}; valid: {', '.join(med)}")
    run = med[family]["run"]
    src = out / "runs" / run / "best"
    if not (src / "policy.safetensors").is_file():
        raise FlutterInputError(f"{src}: no policy.safetensors")
    cfg = json.loads((src / "config.json").read_text())
    cfg["promoted_from"] = {"sweep": str(out), "family": family, "run": run,
                            "validation_score": med[family]["validation_score"],
                            "ranking_by_validation": med[family]["ranking_by_validation"]}

    def write(tmp: Path) -> None:
        shutil.copytree(src, tmp, dirs_exist_ok=True)
        (tmp / "config.json").write_text(json.dumps(cfg, indent=2, default=str))

    atomic_dir(Path(target), write)
    return cfg["promoted_from"]


def sweep_report(agg: dict, evaluations: dict) -> str:
    """Markdown: the verdict (:func:`benchmarks.verdict.verdict_report`) and each family's median seed."""

    lines = [verdict_report(agg, evaluations).rstrip("\n")]
    if agg.get("median_seed"):
        lines += ["", "Median seed of each family by its validation score (train-split evaluations only):", ""]
        lines += [f"- {fam}: {m['run']}" for fam, m in agg["median_seed"].items()]
    return "\n".join(lines) + "\n"


__all__ = ["SPLIT_PATH", "aggregate", "condition_kwargs", "evaluate_on_split", "load_split", "run_sweep",
           "sweep_report"]
