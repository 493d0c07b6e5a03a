"""The sweep's trainings as Ray Tune trials (``flutter-bench sweep --backend ray``).

One trial per (algorithm, observation, seed), each with its CPU need
(``tune.with_resources``).  A trial trains in a private copy of its run folder and, after
each of the project's own exact-resume checkpoints (:func:`agents.learners.train.train`'s
``on_checkpoint``), reports that folder to Tune as a ``tune.Checkpoint``: Tune stores it
under ``storage`` (``--out``/tune by default; on a multi-node cluster a folder every node
mounts, or a cloud URI, as Ray requires).  A trial whose worker dies is restarted by Tune
(``max_failures``) from its last reported checkpoint, which the project's resume continues
bit for bit.  An interrupted sweep (Ctrl-C, a lost driver) is continued by running the same
command again, from the project's own data only: finished runs in ``--out`` are not rerun, and
each unfinished one starts a fresh Tune experiment's trial from its newest checkpoint in
``storage`` (a copy of its run folder: safetensors, JSON, ``allow_pickle=False`` npz, checked
whole by the resume).  Tune's own state files (``tuner.pkl``, ``experiment_state-*.json``,
searcher states: pickles, or JSON that may embed one) are written by Tune and never read back:
``Tuner.restore`` is not used, so a sweep folder handed over runs no code.  When a trial
finishes, the driver copies its final checkpoint into
``--out``/runs/<name> (to a temporary name, then renamed), so the evaluation and the report
read the same layout as the local backend.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import replace
from pathlib import Path
from typing import Sequence

from agents.learners.checkpoint import atomic_dir
from benchmarks.running.executors import RayExecutor, _blas_single_thread, _require_ray
from benchmarks.studies.sweep import TrainingJob, _train_one, check_run_matches, run_finished
from flutter_env._validate import FlutterInputError
from flutter_env.records.files import read_json

#: Tune's checkpoint folders of a trial (each a copy of the project's run folder)
CHECKPOINT_GLOB = "checkpoint_*"


def _trial(config: dict) -> None:
    """Body of one trial: train (resuming from Tune's checkpoint where it gives one) and
    report the run folder after every checkpoint and at the end."""
    import tempfile

    import torch
    from ray import tune

    run = Path(tempfile.mkdtemp(prefix="flutter-trial-")) / "run"
    given = tune.get_checkpoint()
    if given is not None:  # a restart of this trial by Tune (max_failures)
        with given.as_directory() as d:
            shutil.copytree(d, run)
    elif config["job"].get("start") is not None:  # a rerun of the sweep: the run's newest checkpoint
        shutil.copytree(config["job"]["start"], run, symlinks=True)
    job = replace(TrainingJob.from_data(config["job"]), run=str(run))

    def report(step: int, done: bool = False) -> None:
        tune.report({"timesteps": int(step), "done": done},
                    checkpoint=tune.Checkpoint.from_directory(str(run)))
        if given is None and not done and job.exit_after is not None and step >= job.exit_after:
            os._exit(1)  # tests: the worker dies after its first checkpoint, as a lost node would

    torch.set_num_threads(1)
    try:
        with _blas_single_thread():
            summary = _train_one(job, on_checkpoint=report)
        if summary.get("interrupted"):
            raise RuntimeError(f"training of {config['job']['run']} stopped at step {summary['timesteps']}")
        if not summary.get("skipped"):
            report(summary["timesteps"], done=True)
    finally:
        shutil.rmtree(run.parent, ignore_errors=True)


class TuneTrainings:
    """Run a sweep's trainings as Ray Tune trials (module docstring).

    ``storage``: Tune's storage (default ``<out>/tune``); ``cpus_per_trial``: each trial's
    CPU need; ``max_failures``: restarts of a trial whose worker dies."""

    def __init__(self, out: str | Path, storage: str | None = None, address: str | None = None,
                 num_cpus: int | None = None, cpus_per_trial: float = 1, max_failures: int = 3):

        _require_ray()
        try:
            import ray.tune  # noqa: F401
        except ImportError:
            raise FlutterInputError("--backend ray trains with Ray Tune: pip install -e \".[ray]\" (the 'ray' extra "
                                    "installs ray[tune])") from None
        self.out = Path(out)
        self.storage = storage or str((self.out / "tune").resolve())
        self.cpus_per_trial = float(cpus_per_trial)
        self.max_failures = int(max_failures)
        self._ray = RayExecutor(address=address, num_cpus=num_cpus)

    def newest_checkpoint(self, job: TrainingJob) -> str | None:
        """The newest of the run's checkpoint folders that earlier experiments left in
        ``storage`` (by the step its own ``checkpoint/state.json`` records; links skipped), or
        None; a folder recorded with other settings (another sweep's run of the same name in a
        shared storage) is skipped.  Only the project's run-folder files are read, never Tune's
        state."""
        best, best_step = None, -1
        for d in Path(self.storage).glob(f"sweep-*/{Path(job.run).name}/{CHECKPOINT_GLOB}"):
            if d.is_symlink() or not d.is_dir() or d.parent.is_symlink() or d.parent.parent.is_symlink():
                continue
            try:
                check_run_matches(d, job)  # another sweep's run of the same name in a shared storage: skipped
                step = int(read_json(d / "checkpoint" / "state.json")["num_timesteps"])
            except (OSError, ValueError, KeyError, TypeError):  # FlutterInputError is a ValueError
                continue
            if step > best_step:
                best, best_step = str(d), step
        return best

    def _experiment_name(self, todo: Sequence[TrainingJob]) -> str:
        """A new experiment of the sweep's content key: ``sweep-KEY-N``, N one above the
        attempts already in ``storage`` (Tune never writes into an earlier one)."""
        data = json.dumps([j.to_data() for j in todo], sort_keys=True, default=str)
        key = hashlib.sha256(data.encode()).hexdigest()[:12]
        taken = [p.name.rsplit("-", 1)[-1] for p in Path(self.storage).glob(f"sweep-{key}-*")]
        return f"sweep-{key}-{1 + max((int(n) for n in taken if n.isdigit()), default=0)}"

    def run(self, jobs: Sequence[TrainingJob]) -> list[tuple[str, str]]:
        """Train every job not yet finished in ``--out``; returns (run, error) for the trials
        that failed beyond their restarts."""
        self._ray._init()
        from ray import tune

        todo = [j for j in jobs if not run_finished(j.run)]
        if not todo:
            return []
        trainable = tune.with_resources(_trial, {"cpu": self.cpus_per_trial})
        space = [{**j.to_data(), "start": self.newest_checkpoint(j)} for j in todo]
        tuner = tune.Tuner(
            trainable,
            param_space={"job": tune.grid_search(space)},
            tune_config=tune.TuneConfig(trial_name_creator=lambda t: Path(t.config["job"]["run"]).name,
                                        trial_dirname_creator=lambda t: Path(t.config["job"]["run"]).name),
            run_config=tune.RunConfig(name=self._experiment_name(todo), storage_path=self.storage, verbose=0,
                                      failure_config=tune.FailureConfig(max_failures=self.max_failures),
                                      checkpoint_config=tune.CheckpointConfig(num_to_keep=2)))
        results = tuner.fit()
        errors = []
        for r in results:
            job = TrainingJob.from_data(r.config["job"])
            if r.error is not None:
                errors.append((job.run, f"{type(r.error).__name__}: {r.error}"))
            elif r.checkpoint is not None and (r.metrics or {}).get("done"):
                with r.checkpoint.as_directory() as d:
                    atomic_dir(Path(job.run), lambda tmp, d=d: shutil.copytree(d, tmp, dirs_exist_ok=True))
        return errors
