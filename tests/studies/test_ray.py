"""The Ray backend (``flutter-bench run --backend ray``), on a local Ray of 2 CPUs.

Reference: the local backend on the same grid (results.json byte for byte), and Ray's own
task retries for a worker that dies mid-task.
"""

import os
import sys

import pytest

from benchmarks.studies.grid import Grid
from benchmarks.studies.suite import run_suite
from flutter_env._validate import FlutterInputError

pytestmark = pytest.mark.slow  # trains, runs Ray or a subprocess suite (the slow lane)

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    yield
    ray.shutdown()


def _grid():
    return Grid(controllers=("open-loop", "lqr-partial"), machs=(0.9,), qbar_ratios=(0.8, 1.5), gust_intensities=(1.0,),
                episodes=2, duration=1.0, boundary_episodes=2, boundary_duration=1.0)


def test_ray_backend_gives_the_local_results(local_ray, tmp_path):
    from benchmarks.running.executors import RayExecutor

    run_suite(_grid(), tmp_path / "local", jobs=1, progress=False)
    run_suite(_grid(), tmp_path / "ray", progress=False, executor=RayExecutor())
    assert (tmp_path / "local" / "results.json").read_bytes() == (tmp_path / "ray" / "results.json").read_bytes()


def test_a_killed_worker_is_retried(local_ray, tmp_path):
    from benchmarks.running.executors import RayExecutor

    def _die_once(item):  # local, so that Ray ships it by value to its workers
        import os as _os

        marker, value = item
        if not _os.path.exists(marker):
            open(marker, "w").close()
            _os._exit(1)  # the worker process dies mid-task, as a killed node would
        return value * 2

    items = [(str(tmp_path / f"m{i}"), i) for i in range(3)]
    out = sorted((item[1], result, err) for item, result, err in RayExecutor().map(_die_once, items))
    assert out == [(0, 0, None), (1, 2, None), (2, 4, None)]
    assert all(os.path.exists(m) for m, _ in items)


def test_without_ray_the_backend_names_the_extra(monkeypatch):
    from benchmarks.running.executors import RayExecutor

    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(FlutterInputError, match=r"\[ray\]"):
        RayExecutor()._init()


def test_sweep_on_ray_resumes_an_interrupted_run_to_the_same_policy(local_ray, tmp_path):
    # Reference: the same two-seed sweep run serially without interruption (every weight equal)
    import json

    from safetensors.torch import load_file

    from agents.learners.train import train
    from benchmarks.running.executors import RayExecutor
    from benchmarks.studies.sweep import TRAIN_SPLIT, run_sweep
    from benchmarks.studies.sweep_config import SweepConfig

    split = {"version": 1, "episodes": 2, "duration_s": 0.4, "seed": 70000,
             "conditions": [{"name": "a", "mach": 0.9, "qbar_ratio": 1.2, "gust_intensity": 1.0, "env": {}}]}
    sp = tmp_path / "split.json"
    sp.write_text(json.dumps(split))
    cfg = SweepConfig(("ppo",), ("partial",), 2, timesteps=512, n_envs=2, split_path=sp, n_resamples=100,
                      eval_every=10**9)
    ref = run_sweep(cfg, tmp_path / "serial", progress=False)
    # seed 1 interrupted after its first checkpoint, before the Ray sweep starts
    run1 = tmp_path / "ray" / "runs" / "ppo-partial-seed1"
    train(algo="ppo", obs="partial", timesteps=512, seed=1, n_envs=2, out=run1,
          env_kwargs=dict(TRAIN_SPLIT), eval_every=10**9, progress=False, checkpoint_every=256, _stop_at=256)
    got = run_sweep(cfg, tmp_path / "ray", progress=False, executor=RayExecutor())
    for s in (0, 1):
        a = load_file(str(tmp_path / "serial" / "runs" / f"ppo-partial-seed{s}" / "final" / "policy.safetensors"))
        b = load_file(str(tmp_path / "ray" / "runs" / f"ppo-partial-seed{s}" / "final" / "policy.safetensors"))
        assert all((a[k] == b[k]).all() for k in a)
    assert got["families"] == ref["families"]
