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

The verdict (:mod:`benchmarks.studies.verdict`): every condition in every aggregate, mean and IQM with
hierarchical-bootstrap intervals over seeds and gust records, P(improvement) with its interval,
and per-condition paired tests with Holm's correction.  ``--policies`` judges registered
learned laws without training (:func:`judge_policies`).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

from agents.controllers.learned import load_learned
from agents.controllers.registry import check_controller, is_learned, make_controller
from agents.learners.checkpoint import has_checkpoint
from agents.learners.run_config import TrainConfig
from agents.learners.threads import single_threaded
from agents.learners.train import train
from benchmarks.measure.split import (
    SPLIT_PATH,
    Split,
    check_reusable,
    evaluate_on_split,
    load_split,
)
from benchmarks.report.verdict import profile_figure, sweep_report
from benchmarks.studies.seeds import median_seeds
from benchmarks.studies.sweep_config import SweepConfig
from benchmarks.studies.verdict import ORACLE, aggregate
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_json, read_record, write_record, write_text
from flutter_env.tasks import ENVELOPE, FAULT_ARGS, FAULTS
from flutter_env.wings import get_wing

CLASSICAL = {"partial": ("lqr-partial", "h2-gust", "hinf-sensors", "lqg-gust"),
             "full": ("lqr-partial", "lqr-full", "h2-gust", "hinf-sensors", "lqg-gust"),
             "sensors": ("lqg-sensors", "hinf-sensors", "lqg-gust")}
#: the observation each classical law reads
LAW_OBSERVATION = {"lqr-partial": "partial", "lqr-full": "full", "h2-gust": "partial", "lqg-sensors": "sensors",
                   "hinf-sensors": "sensors", "lqg-gust": "sensors"}
#: the laws whose design reads the environment's actuator or sensors: shown redesigned per test
#: condition as labelled "oracle redesign" rows (never their score)
ORACLE_LAWS = ("hinf-sensors", "lqg-gust", "h2-gust")
#: the train split and its domain randomisation (``--randomise``): the envelope task's faults
#: (:data:`flutter_env.tasks.ENVELOPE`, :data:`flutter_env.tasks.FAULTS`) and robust training's
#: loop perturbations, a gain (uniform) and a delay in steps (each integer of the range equally
#: likely), their defaults the range chosen on validation for ``ppo-partial-robust``
TRAIN_SPLIT = ENVELOPE
RANDOMISE = {**FAULTS, "loop_gain": (0.85, 1.2), "loop_delay": (0, 1)}
RANDOMISE_ARGS = {**FAULT_ARGS, "loop_gain": "loop_gain", "loop_delay": "loop_delay"}


class SweepInterrupted(KeyboardInterrupt):
    """A signal stopped a training of the sweep: the sweep stops too (``signal``: its name)."""

    def __init__(self, signal: str, message: str):
        super().__init__(message)
        self.signal = signal


def train_split(qbar: tuple[float, float] | None = None, randomise: dict | Sequence[str] | None = None) -> dict:
    """The train split's environment arguments: :data:`TRAIN_SPLIT`, its q̄ ratio range
    replaced by ``qbar``, and domain randomisation of each name in ``randomise``
    (authority, lag, noise, loop_gain, loop_delay: :data:`RANDOMISE`'s range, or a mapping name -> (low, high))."""
    env = dict(TRAIN_SPLIT)
    if qbar is not None:
        env["qbar_ratio"] = {"uniform": [float(qbar[0]), float(qbar[1])]}
    items = dict(randomise) if isinstance(randomise, dict) else {n: None for n in (randomise or ())}
    for name, rng in items.items():
        if name not in RANDOMISE:
            raise FlutterInputError(f"randomise: unknown name {name!r}; valid: {', '.join(RANDOMISE)}")
        lo, hi = RANDOMISE[name] if rng is None else rng
        if name == "loop_delay":
            if not (float(lo).is_integer() and float(hi).is_integer() and 0 <= lo <= hi):
                raise FlutterInputError(f"randomise: loop_delay must be whole steps 0 <= LOW <= HIGH, got {lo}:{hi}")
            env["loop_delay"] = list(range(int(lo), int(hi) + 1))
        else:
            env[RANDOMISE_ARGS[name]] = {"uniform": [float(lo), float(hi)]}

    EnvConfig.from_kwargs(**{k: v for k, v in env.items()})  # fail now on a bad range
    return env


def sweep_train_env(qbar: tuple[float, float] | None, randomise: dict | None, at_design_point: bool,
                    curriculum_given: bool) -> dict | None:
    """The sweep's training environment: None (the train split), the train split with ``qbar``
    and ``randomise`` (:func:`train_split`), or ``{}`` at the design point (the environment's
    defaults, no curriculum: how the design-point laws are trained)."""
    if at_design_point:
        given = [o for o, v in (("--train-qbar-ratio", qbar is not None), ("--randomise", bool(randomise)),
                                ("--curriculum", curriculum_given)) if v]
        if given:
            raise FlutterInputError(f"--train-at-design-point trains at one fixed condition: leave out {given[0]}")
        return {}
    return train_split(qbar, randomise) if qbar is not None or randomise else None


def run_finished(run: str | Path) -> bool:
    """Whether a run folder holds a finished (not interrupted) training."""
    summary = Path(run) / "summary.json"
    return summary.is_file() and not read_json(summary).get("interrupted")


@dataclass(frozen=True)
class TrainingJob:
    """One training run of a sweep: its folder ``run`` and its options (a validated
    :class:`~agents.learners.run_config.TrainConfig`).  ``stop_at`` and ``exit_after`` (tests)
    stop the run after its first checkpoint at or beyond that many steps, as an interruption
    would, or end a Tune worker's process there, as a lost node would."""

    run: str
    options: TrainConfig
    stop_at: int | None = None
    exit_after: int | None = None

    @property
    def name(self) -> str:
        return Path(self.run).name

    def to_data(self) -> dict:
        """Plain data (a Tune trial's config): the run, the options' fields, the test hooks."""
        return asdict(self)

    @classmethod
    def from_data(cls, d: dict) -> "TrainingJob":
        return cls(d["run"], TrainConfig(**d["options"]), d.get("stop_at"), d.get("exit_after"))


def check_run_matches(run: Path, job: TrainingJob) -> None:
    """A run folder found on disk is finished or resumed only where its recorded configuration
    is the job's (algorithm, observation, seed, budget, copies, environment, evaluation cadence,
    curriculum); otherwise a one-line error names the difference (never a silent reuse)."""
    try:
        cfg = json.loads((run / "config.json").read_text())
    except (OSError, ValueError) as exc:
        raise FlutterInputError(f"{run}/config.json is unreadable ({exc}); remove the run folder") from None

    def canon(v):
        return json.loads(json.dumps(v, default=str))

    o = job.options
    want = {"algo": o.algo, "obs": o.obs, "seed": o.seed, "env": canon(o.env_kwargs), "eval every": o.eval_every,
            "curriculum": canon(o.curriculum), "augmentation": o.augmentation.to_data()}
    have = {"algo": cfg.get("algo"), "obs": cfg.get("obs"), "seed": cfg.get("seed"),
            "env": canon(cfg.get("env_kwargs")), "eval every": (cfg.get("eval") or {}).get("every"),
            "curriculum": canon(cfg.get("curriculum")), "augmentation": cfg.get("augmentation")}
    if o.timesteps is not None:
        want["timesteps"], have["timesteps"] = o.timesteps, cfg.get("timesteps")
    if o.n_envs is not None:
        want["n_envs"], have["n_envs"] = o.n_envs, cfg.get("n_envs")
    diff = [f"{k} {have[k]!r} (this sweep: {want[k]!r})" for k in want if have[k] != want[k]]
    if diff:
        raise FlutterInputError(f"{run} was trained with other settings: {'; '.join(diff)}; use a new --out "
                                "folder or remove the run")


def _train_one(job: TrainingJob, progress: bool = False, on_checkpoint=None) -> dict:
    """One training run of the sweep (a task for an executor, or a Ray Tune trial's body):
    resume it where it has a checkpoint, skip it where it has finished.  ``on_checkpoint(step)``
    is called after each checkpoint is on disk."""

    run = Path(job.run)
    if run_finished(run) or has_checkpoint(run):
        check_run_matches(run, job)
    if run_finished(run):
        return {"run": str(run), "skipped": True}
    if has_checkpoint(run):
        return train(resume=run, progress=progress, on_checkpoint=on_checkpoint)
    return train(job.options, out=run, progress=progress, force=run.exists(), on_checkpoint=on_checkpoint,
                 _stop_at=job.stop_at)


def evaluation_job(out: Path, name: str, kind: str, obs: str, split: Split, episodes, duration,
                   law: str | None = None) -> dict:
    """The job of one law's split evaluation: ``kind`` 'run' (a sweep run's best/), 'policy' (a
    registered learned law), 'classical', 'oracle' (a classical law redesigned per condition) or
    'submission' (the controller name ``law``, shown as ``name``)."""
    slug = name.replace(ORACLE, ".oracle")
    return {"path": str(Path(out) / "evaluations" / f"{slug}.json"), "run": str(Path(out) / "runs" / name),
            "name": name, "kind": kind, "obs": obs, "split": split, "episodes": episodes, "duration": duration,
            "law": law}


def _evaluate_one(job: dict) -> dict:
    """One law's evaluation on the split (a task for an executor), written atomically."""

    path = Path(job["path"])
    if path.is_file():
        ev = read_record(path)
        check_reusable(ev, job, path)
        return ev

    with single_threaded():  # the same numbers whichever executor runs the job
        if job["kind"] == "run":
            policy = load_learned(job["run"], job["name"])  # best/, else final/ (a curriculum that never widened)
            if policy.config.get("augmentation"):  # a history or residual law: built per Mach by the registry
                policy = f"ppo:{job['run']}"
        else:
            policy = job.get("law") or job["name"].replace(ORACLE, "")
        ev = evaluate_on_split(policy, job["obs"], job["split"], episodes=job["episodes"], duration=job["duration"],
                               oracle=job["kind"] == "oracle")
    write_record(path, ev, indent=2)
    return ev


def training_jobs(config: SweepConfig, out: str | Path) -> tuple[dict[str, list[str]], list[TrainingJob]]:
    """The sweep's families (name -> run names) and one job a training run: every family of
    ``config`` × its seeds."""
    env = dict(TRAIN_SPLIT if config.train_env is None else config.train_env)
    families: dict[str, list[str]] = {}
    jobs = []
    for a, o, aug in config.families:
        t = config.timesteps
        steps = t.get(a) if isinstance(t, dict) else t
        fam = f"{a}-{o}" + (f"-{aug.slug}" if aug.active else "")
        families[fam] = []
        for s in range(config.seeds):
            name = f"{fam}-seed{s}"
            families[fam].append(name)
            opts = TrainConfig(algo=a, obs=o, timesteps=steps, seed=s, n_envs=config.n_envs, env_kwargs=env,
                               config=config.config,
                               eval_every=config.eval_every, checkpoint_every=config.checkpoint_every,
                               curriculum=config.curriculum, history=aug.history, residual=aug.residual,
                               authority=aug.authority)
            jobs.append(TrainingJob(str(Path(out) / "runs" / name), opts))
    return families, jobs


def run_sweep(config: SweepConfig, out: str | Path, progress: bool = True, executor=None, trainer=None) -> dict:
    """The whole sweep (module docstring) of ``config`` into ``out``; returns the aggregate.
    ``executor``: where the trainings and evaluations run (:mod:`benchmarks.running.executors`: local
    processes, or Ray tasks with ``--backend ray``); default: one at a time in this process,
    with progress bars.  ``trainer``: where the trainings run instead, when given (an object
    whose ``run(jobs)`` returns the failed (run, error) pairs:
    :class:`benchmarks.running.tuning.TuneTrainings`, Ray Tune trials)."""

    split = load_split(config.split_path)
    out = Path(out)
    families, jobs = training_jobs(config, out)
    out.mkdir(parents=True, exist_ok=True)
    config.record(out)
    if trainer is not None:
        errors = trainer.run(jobs)
        if errors:
            raise FlutterInputError("training failed: " + "; ".join(f"{r}: {e.splitlines()[0]}" for r, e in errors))
    elif executor is None:
        for job in jobs:
            summary = _train_one(job, progress)
            if summary.get("signal"):  # Ctrl-C or SIGTERM stops the sweep, not just this training
                raise SweepInterrupted(summary["signal"], f"interrupted ({summary['signal']}) in {job.run}: its "
                                       "checkpoint is kept; rerun the same command to resume the sweep")
    else:
        errors = [(item.run, err) for item, _, err in executor.map(_train_one, jobs) if err is not None]
        if errors:
            raise FlutterInputError("training failed: " + "; ".join(f"{r}: {e.splitlines()[0]}" for r, e in errors))
    classical = sorted({c for o in config.observations for c in CLASSICAL[o]})
    laws = [(j.name, "run", j.options.obs) for j in jobs]
    agg = judge(out, laws, families, classical, split, config.split_path, config.episodes, config.duration, executor,
                config.n_resamples)
    evaluations = agg.pop("_evaluations")
    agg["median_seed"] = median_seeds(out, families)
    write_record(out / "aggregate.json", agg, indent=2, default=float)
    write_text(out / "report.md", sweep_report(agg, evaluations))
    profile_figure(agg, out / "profile.png")
    return agg


def judge(out: Path, laws: list[tuple], families: dict[str, list[str]], classical: Sequence[str],
          split: Split, split_path, episodes, duration, executor, n_resamples: int) -> dict:
    """Evaluate the learned ``laws`` ((name, kind, observation[, controller name])), the ``classical`` laws and their
    oracle-redesign rows on the split (each written to ``out/evaluations/``, reused when
    present) and aggregate (:func:`benchmarks.studies.verdict.aggregate`); the evaluations ride along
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

    print(f"judging {n} laws on the split ({len(split.conditions)} conditions); each line is one law",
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
    agg = aggregate(evaluations, families, classical, split.names, n_resamples=n_resamples)
    shown = "benchmarks/test_split.json" if Path(split_path).resolve() == SPLIT_PATH else str(split_path)

    agg["split"] = {"path": shown, "version": split.version, "seed": split.seed,
                    "seed_range": PROTOCOL.seed_range(split.seed, int(episodes or split.episodes))}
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
    write_record(out / "aggregate.json", agg, indent=2, default=float)
    write_text(out / "report.md", sweep_report(agg, evaluations))
    profile_figure(agg, out / "profile.png")
    return agg


__all__ = ["SPLIT_PATH", "Split", "aggregate", "evaluate_on_split", "load_split", "run_sweep"]
