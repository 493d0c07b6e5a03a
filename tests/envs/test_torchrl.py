"""torchrl as a client: its standard entry point ``GymEnv`` on every registered task, single and
with ``num_envs`` (gymnasium's ``AsyncVectorEnv`` underneath), and its collector on the batched twin.

Reference: torchrl's own ``check_env_specs`` (a rollout's tensors against the specs it derived
from the task's spaces) and the task's spaces themselves.  Slow lane: each ``num_envs`` case
spawns worker processes.
"""

from __future__ import annotations

import multiprocessing

import gymnasium as gym
import numpy as np
import pytest

import flutter_env  # noqa: F401  (registers the tasks)

torchrl_envs = pytest.importorskip("torchrl.envs")
pytestmark = pytest.mark.slow

TASKS = sorted(k for k in gym.registry if k.startswith("Flutter"))


@pytest.fixture(autouse=True, scope="module")
def _default_start_method():
    # importing torchrl sets the process-wide start method to spawn; the rest of the suite runs
    # on the platform's default
    yield
    multiprocessing.set_start_method(None, force=True)


def test_every_task_is_registered_for_torchrl():
    assert "FlutterSuppression-v0" in TASKS and len(TASKS) >= 9


@pytest.mark.parametrize("task", TASKS)
def test_gymenv_on_every_task(task):
    from torchrl.envs.utils import check_env_specs

    env = torchrl_envs.GymEnv(task)
    check_env_specs(env, seed=0)
    td = env.rollout(5)
    space = gym.spec(task).make().observation_space
    assert td.batch_size == (5,)
    assert tuple(td["observation"].shape) == (5, *space.shape)
    assert np.isfinite(td["next", "reward"].numpy()).all()
    env.close()
    # the workers are spawned processes that have not imported flutter_env: gymnasium's
    # "module:id" form imports it there
    venv = torchrl_envs.GymEnv(f"flutter_env:{task}", num_envs=2)
    tdv = venv.rollout(5)
    assert tdv.batch_size == (2, 5)
    assert tuple(tdv["observation"].shape) == (2, 5, *space.shape)
    venv.close()


def test_collector_on_the_twin():
    # the twin (gymnasium's vector_entry_point) with same-step autoreset, the mode torchrl's
    # GymWrapper takes; a random-policy collector yields whole batches across an episode's end
    import torchrl.collectors as collectors

    # torchrl 0.15 names it Collector; earlier releases SyncDataCollector
    Collector = getattr(collectors, "Collector", None) or collectors.SyncDataCollector

    venv = gym.make_vec("FlutterSuppression-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        max_episode_steps=30, autoreset_mode="same_step")
    env = torchrl_envs.GymWrapper(venv)
    collector = Collector(env, policy=None, frames_per_batch=80, total_frames=160)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    assert all(b.numel() == 80 for b in batches)
    # 2 x 20 steps a copy: the 30-step episodes end inside the second batch
    assert bool(batches[1]["next", "truncated"].any())
