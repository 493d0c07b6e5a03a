"""Robust training: the loop gain and delay between the law's command and the actuator drawn per
episode (EnvConfig.loop_gain / loop_delay as draws), deterministic, exact through a resume, and
refused where a fixed loop is needed."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.sb3 import FlutterVecEnv

ROBUST = {"loop_gain": {"uniform": [0.5, 2.0]}, "loop_delay": {"choice": [0, 1, 2, 3]}}


def test_loop_draws_are_per_episode_and_follow_the_seed():
    # Reference: the configuration's own draw order (draw_loop after the actuator draws, from
    # the copy's generator): two twins of one seed draw the same loops, another seed others;
    # each draw lies in its range and a fixed loop draws nothing (nominal 1, 0)
    a, b, c = (FlutterVecEnv(8, seed=s, **ROBUST) for s in (3, 3, 4))
    for v in (a, b, c):
        v.reset()
    np.testing.assert_array_equal(a.core.per_copy.loop_gain, b.core.per_copy.loop_gain)
    np.testing.assert_array_equal(a.core.per_copy.loop_delay, b.core.per_copy.loop_delay)
    assert not np.array_equal(a.core.per_copy.loop_gain, c.core.per_copy.loop_gain)
    gain, delay = a.core.per_copy.loop_gain, a.core.per_copy.loop_delay
    assert np.all((gain >= 0.5) & (gain <= 2.0)) and set(delay) <= {0, 1, 2, 3}
    assert EnvConfig.from_kwargs(**ROBUST).nominal_loop == (1.0, 0)
    assert EnvConfig.from_kwargs(loop_gain=1.5, loop_delay=2).nominal_loop == (1.5, 2)


def test_a_delay_of_k_steps_shifts_the_command_by_k():
    # Reference: the definition of a pure delay: with gain 1 and delay k the actuator receives
    # the action of k steps before (zero before the episode)
    v = FlutterVecEnv(1, seed=0, loop_delay={"choice": [2]})
    v.reset()
    assert v.core.per_copy.loop_delay[0] == 2
    out = []
    for t in range(6):
        v.core.steps[:] = t
        out.append(v.core.per_copy.perturb(np.array([float(t + 1)])).item())
    assert out == [0.0, 0.0, 1.0, 2.0, 3.0, 4.0]


@pytest.mark.slow
def test_robust_run_resumes_exactly(tmp_path):
    # Reference: the uninterrupted run (as tests/learners/test_ppo.py): the drawn loops and their buffer
    # are in the checkpoint
    from training_helpers import TINY  # tests/training_helpers.py

    from agents.controllers.learned import load_learned
    from agents.learners.train import train

    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY.replace("3072", "2048"))
    kw = dict(obs="partial", seed=2, config=cfg, eval_every=1024, eval_episodes=2, eval_duration=0.4,
              checkpoint_every=1024, progress=False, env_kwargs={**ROBUST, "authority": {"uniform": [0.8, 1.2]}})
    train(out=tmp_path / "full", **kw)
    train(out=tmp_path / "part", _stop_at=1024, **kw)
    train(resume=tmp_path / "part", progress=False)
    a, b = load_learned(tmp_path / "full" / "final"), load_learned(tmp_path / "part" / "final")
    for va, vb in zip(a.policy.state_dict().values(), b.policy.state_dict().values()):
        np.testing.assert_array_equal(va.numpy(), vb.numpy())


@pytest.mark.parametrize("kw,msg", [
    ({"loop_delay": {"uniform": [0, 3]}}, r"loop_delay draws must be a choice of integers"),
    ({"loop_delay": {"choice": [0, 1.5]}}, r"loop_delay must be an integer in \[0, 100\]"),
    ({"loop_gain": {"uniform": [0.0, 2.0]}}, r"loop_gain"),
])
def test_bad_loop_draws_are_one_line(kw, msg):
    with pytest.raises(FlutterInputError, match=msg):
        EnvConfig.from_kwargs(**kw)


def test_the_engine_and_the_plant_refuse_drawn_loops():
    import flutter_env
    from flutter_env.evaluation.runs import run_episodes

    with pytest.raises(FlutterInputError, match="per-episode draws"):
        run_episodes("lqr-partial", {"observation": "partial", **ROBUST}, 1, 0.1, 0)
    with pytest.raises(FlutterInputError, match="perturb a loop, not the plant"):
        flutter_env.plant("newsom", 0.9, 1.5, dt=0.002, **ROBUST)
