"""The sweep's trainings as Ray Tune trials (``flutter-bench sweep --backend ray``), on a local
Ray of 2 CPUs.

Reference: the same trainings run serially in this process without interruption (every
weight of every final policy equal), for an uninterrupted Tune sweep, for a trial whose
worker dies after its first checkpoint (Tune restarts it from that checkpoint) and for an
interrupted sweep continued from its run's own checkpoint (the finished trial is not rerun),
with a pickle planted in every state file of Tune's, none of which may run.
"""

import json
from dataclasses import replace

import pytest

pytestmark = pytest.mark.slow  # trains, runs Ray or a subprocess suite (the slow lane)

ray = pytest.importorskip("ray")
pytest.importorskip("ray.tune")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    yield
    ray.shutdown()


KW = dict(timesteps=2048, n_envs=2, eval_every=10**9, checkpoint_every=512)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    from benchmarks.studies.sweep import _train_one, training_jobs
    from benchmarks.studies.sweep_config import SweepConfig

    out = tmp_path_factory.mktemp("serial")
    _, jobs = training_jobs(SweepConfig(("ppo",), ("partial",), 2, **KW), out)
    for job in jobs:
        _train_one(job)
    return out


def _same_policies(a, b) -> bool:
    from safetensors.torch import load_file

    for s in (0, 1):
        pa = load_file(str(a / "runs" / f"ppo-partial-seed{s}" / "final" / "policy.safetensors"))
        pb = load_file(str(b / "runs" / f"ppo-partial-seed{s}" / "final" / "policy.safetensors"))
        if set(pa) != set(pb) or not all((pa[k] == pb[k]).all() for k in pa):
            return False
    return True


def test_tune_trials_give_the_serial_policies(local_ray, reference, tmp_path):
    from benchmarks.running.tuning import TuneTrainings
    from benchmarks.studies.sweep import training_jobs
    from benchmarks.studies.sweep_config import SweepConfig

    _, jobs = training_jobs(SweepConfig(("ppo",), ("partial",), 2, **KW), tmp_path)
    assert TuneTrainings(tmp_path).run(jobs) == []
    assert _same_policies(reference, tmp_path)
    assert TuneTrainings(tmp_path).run(jobs) == []  # finished runs are not trained again


def test_a_killed_trial_resumes_from_its_checkpoint(local_ray, reference, tmp_path):
    from benchmarks.running.tuning import TuneTrainings
    from benchmarks.studies.sweep import training_jobs
    from benchmarks.studies.sweep_config import SweepConfig

    _, jobs = training_jobs(SweepConfig(("ppo",), ("partial",), 2, **KW), tmp_path)
    jobs[1] = replace(jobs[1], exit_after=512)  # seed 1's worker dies after its first checkpoint
    assert TuneTrainings(tmp_path, max_failures=2).run(jobs) == []
    assert _same_policies(reference, tmp_path)


def _plant_payloads(storage, marker) -> int:
    """A pickle that creates ``marker`` when loaded, in each kind of Tune state file: tuner.pkl,
    a CLOUDPICKLE_FALLBACK value in experiment_state-*.json, a searcher's basic-variant-state."""
    import pickle

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    blob = pickle.dumps(Evil())
    planted = 0
    for exp in storage.glob("sweep-*"):
        (exp / "tuner.pkl").write_bytes(blob)
        fallback = {"_type": "CLOUDPICKLE_FALLBACK", "value": blob.hex()}
        for state in [*exp.glob("experiment_state-*.json"), exp / "experiment_state-2000-01-01_00-00-00.json"]:
            state.write_text(json.dumps({"trial_data": [[json.dumps({"config": fallback}), "{}"]],
                                         "experiment_data": fallback}))
        for state in [*exp.glob("basic-variant-state-*.json"), exp / "basic-variant-state-2000-01-01.json"]:
            state.write_bytes(blob)
        planted += 3
    return planted


def test_an_interrupted_sweep_continues_from_its_own_checkpoints_only(local_ray, reference, tmp_path):
    # Reference: the serial trainings; and a marker file that any unpickling of Tune's state
    # would create (the three payload kinds of a handed-over or tampered storage)
    from benchmarks.running.tuning import TuneTrainings
    from benchmarks.studies.sweep import training_jobs
    from benchmarks.studies.sweep_config import SweepConfig

    _, jobs = training_jobs(SweepConfig(("ppo",), ("partial",), 2, **KW), tmp_path)
    jobs[1] = replace(jobs[1], stop_at=1024)  # seed 1 stops after a checkpoint: the sweep ends unfinished
    errors = TuneTrainings(tmp_path, max_failures=0).run(jobs)
    assert [r for r, _ in errors] == [jobs[1].run]
    finished = (tmp_path / "runs" / "ppo-partial-seed0" / "summary.json").read_text()
    assert not (tmp_path / "runs" / "ppo-partial-seed1").exists()  # nothing partial in --out
    marker = tmp_path / "ran"
    assert _plant_payloads(tmp_path / "tune", marker) >= 3
    # the same command again: seed 1 continues from its newest checkpoint in the storage
    t = TuneTrainings(tmp_path)
    assert t.newest_checkpoint(jobs[1]) is not None and t.newest_checkpoint(jobs[0]) is not None
    assert t.run(jobs) == []
    assert not marker.exists()
    assert (tmp_path / "runs" / "ppo-partial-seed0" / "summary.json").read_text() == finished  # not rerun
    assert _same_policies(reference, tmp_path)
    assert len(list((tmp_path / "tune").glob("sweep-*"))) == 2  # a new experiment, the old one not rewritten


def test_ray_options_need_the_ray_backend(tmp_path, capsys):
    from benchmarks.cli import main

    assert main(["sweep", "--storage", str(tmp_path), "--out", str(tmp_path / "o"), "--seeds", "1"]) == 2
    assert "--backend ray" in capsys.readouterr().err
