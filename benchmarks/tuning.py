"""The sweep's trainings as Ray Tune trials (``flutter-bench sweep --backend ray``).

One trial per (algorithm, observation, seed), each with its CPU need
(``tune.with_resources``).  A trial trains in a private copy of its run folder and, after
each of the project's own exact-resume checkpoints (:func:`agents.learners.train.train`'s
``on_checkpoint``), reports that folder to Tune as a ``tune.Checkpoint``: Tune stores it
under ``storage`` (``--out``/tune by default; on a multi-node cluster a folder every node
mounts, or a cloud URI, as Ray requires).  A trial whose worker dies is restarted by Tune
(``max_failures``) from its last reported checkpoint, which the project's resume continues
bit for bit.  An interrupted sweep (Ctrl-C, a lost driver) is continued by running the same
command again: the experiment is found by the sweep's content key and restored with
``Tuner.restore`` (finished trials are not rerun, unfinished and errored ones continue from
their checkpoints) — only when its ``tuner.pkl``, a pickle, carries this user's signature
(:mod:`benchmarks.trust`), so that a sweep folder handed over runs no code.  When a trial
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
from benchmarks.executors import RayExecutor, _blas_single_thread, _require_ray
from benchmarks.sweep import TrainingJob, _train_one, run_finished
from benchmarks.trust import sign, signed_by_user
from flutter_env._validate import FlutterInputError
from flutter_env.files import write_text

#: the experiment being run, by content key (so that a rerun restores it)
STATE_FILE = "experiment.json"


def _trial(config: dict) -> None:
    """Body of one trial: train (resuming from Tune's checkpoint where it gives one) and
    report the run folder after every checkpoint and at the end."""
    import tempfile

    import torch
    from ray import tune

    run = Path(tempfile.mkdtemp(prefix="flutter-trial-")) / "run"
    given = tune.get_checkpoint()
    if given is not None:
        with given.as_directory() as d:
            shutil.copytree(d, run)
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

    def _state(self) -> Path:
        return self.out / f"tune-{STATE_FILE}"

    def restorable(self, previous: dict) -> bool:
        """Whether the experiment a state record names may be restored: its ``tuner.pkl`` (a
        pickle) exists and carries this user's signature (:mod:`benchmarks.trust`); one that
        exists unsigned or signed otherwise is refused (never unpickled)."""

        if not str(previous.get("name", "")).startswith("sweep-") or "/" in previous["name"]:
            raise FlutterInputError(f"{self._state()}: not an experiment record of this project")
        pkl = Path(self.storage) / previous["name"] / "tuner.pkl"
        if not pkl.exists():
            return False
        if not signed_by_user(pkl, previous.get("tuner_pkl_hmac")):
            raise FlutterInputError(f"{pkl} was not written by a sweep of yours (no valid signature in "
                                    f"{self._state().name}): restoring it would unpickle it, so it is refused; "
                                    f"delete {pkl.parent} to start the experiment afresh")
        return True

    def _sign_while(self, state: Path, stop) -> None:
        """Sign ``tuner.pkl`` as soon as Tune writes it and again whenever it changes, until
        ``stop`` (a driver lost mid-sweep leaves a signed experiment to restore)."""
        seen = None
        while not stop.wait(0.5):
            try:
                pkl = Path(self.storage) / json.loads(state.read_text())["name"] / "tuner.pkl"
                mark = pkl.stat().st_mtime_ns if pkl.is_file() else None
            except (OSError, ValueError, KeyError):
                continue
            if mark is not None and mark != seen:
                self._sign(state)
                seen = mark

    def _sign(self, state: Path) -> None:
        """Record the signature of the experiment's ``tuner.pkl`` in the state record."""

        if not state.is_file():
            return
        rec = json.loads(state.read_text())
        pkl = Path(self.storage) / rec["name"] / "tuner.pkl"
        if pkl.is_file() and not pkl.is_symlink():
            rec["tuner_pkl_hmac"] = sign(pkl)
            write_text(state, json.dumps(rec, indent=2))

    def run(self, jobs: Sequence[TrainingJob]) -> list[tuple[str, str]]:
        """Train every job not yet finished in ``--out``; returns (run, error) for the trials
        that failed beyond their restarts."""
        self._ray._init()
        from ray import tune

        todo = [j for j in jobs if not run_finished(j.run)]
        if not todo:
            return []
        names = sorted(j.name for j in todo)
        state = self._state()
        previous = json.loads(state.read_text()) if state.is_file() else None
        trainable = tune.with_resources(_trial, {"cpu": self.cpus_per_trial})
        if previous and set(names) <= set(previous["trials"]) and self.restorable(previous):
            tuner = tune.Tuner.restore(f"{self.storage}/{previous['name']}", trainable,
                                       resume_unfinished=True, resume_errored=True)
        else:
            data = json.dumps([j.to_data() for j in todo], sort_keys=True, default=str)
            key = hashlib.sha256(data.encode()).hexdigest()[:12]
            name = f"sweep-{key}"
            write_text(state, json.dumps({"name": name, "trials": names, "storage": self.storage}, indent=2))
            tuner = tune.Tuner(
                trainable,
                param_space={"job": tune.grid_search([j.to_data() for j in todo])},
                tune_config=tune.TuneConfig(trial_name_creator=lambda t: Path(t.config["job"]["run"]).name,
                                            trial_dirname_creator=lambda t: Path(t.config["job"]["run"]).name),
                run_config=tune.RunConfig(name=name, storage_path=self.storage, verbose=0,
                                          failure_config=tune.FailureConfig(max_failures=self.max_failures),
                                          checkpoint_config=tune.CheckpointConfig(num_to_keep=2)))
        import threading

        stop = threading.Event()
        watcher = threading.Thread(target=self._sign_while, args=(state, stop), daemon=True)
        watcher.start()
        try:
            results = tuner.fit()
        finally:
            stop.set()
            watcher.join()
            self._sign(state)
        errors = []
        unfinished = False
        for r in results:
            job = TrainingJob.from_data(r.config["job"])
            if r.error is not None:
                errors.append((job.run, f"{type(r.error).__name__}: {r.error}"))
            elif r.checkpoint is not None and (r.metrics or {}).get("done"):
                with r.checkpoint.as_directory() as d:
                    atomic_dir(Path(job.run), lambda tmp, d=d: shutil.copytree(d, tmp, dirs_exist_ok=True))
            elif not run_finished(job.run):
                unfinished = True
        if not errors and not unfinished:
            state.unlink(missing_ok=True)
        return errors
