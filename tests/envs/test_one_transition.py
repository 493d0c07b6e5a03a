"""The one transition: the fast path, the non-finite state and the core's state round trip against
the one transition function; the configuration's distributions and choices."""

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils import seeding

from agents.learners.run_config import new_run_config
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.observation import OBS_BOUND
from flutter_env.evaluation.distributions import Choice, Uniform

# -- the one transition ------------------------------------------------------------------------

ACTUATORS = [{"actuator": "ideal"}, {"actuator": "limited"}, {"actuator": "limited", "actuator_lag": 0.01}]
REWARDS = [{"reward": "default"}, {"reward": "lqr", "lqr_Q": 1e3 * np.eye(15), "lqr_R": 2.0}]
GUSTS = ["von_karman", "dryden", "white", "none"]
OBSERVATIONS = ["full", "partial", "sensors"]


@pytest.mark.parametrize("act, rew, gust, obs", list(itertools.product(ACTUATORS, REWARDS, GUSTS, OBSERVATIONS)),
                         ids=lambda v: v if isinstance(v, str) else "-".join(str(x) for x in v.values())[:24])
def test_fast_path_equals_the_one_transition(act, rew, gust, obs):
    # Reference: FlutterCore.step (the one transition over arrays); the single environment's
    # scalar path step1/observe1 must give the same numbers in every configuration
    kw = dict(qbar_ratio=1.5, gust=gust, observation=obs, **act, **rew)
    a, b = FlutterCore(1, **kw), FlutterCore(1, **kw)
    a.reset_one(0, seeding.np_random(4)[0])
    b.reset_one(0, seeding.np_random(4)[0])
    actions = np.random.default_rng(1).uniform(-1.3, 1.3, 120)
    for u in actions:
        r1, te1, tr1, cl1, ps1, rs1, tip1 = a.step1(u)
        out = b.step(np.array([u]))
        np.testing.assert_allclose(a.observe1(), b.observe()[0], rtol=1e-12, atol=1e-300)
        assert r1 == pytest.approx(out["reward"][0], rel=1e-12, abs=1e-15)
        assert (te1, tr1, cl1, ps1, rs1) == (out["terminated"][0], out["truncated"][0], out["clipped"][0],
                                             out["position_saturated"][0], out["rate_saturated"][0])
        assert tip1 == pytest.approx(out["tip"][0], rel=1e-12, abs=1e-300)
        if te1:
            break


def test_non_finite_state_observed_alike_in_both_paths():
    # Pins a drift fixed by the one observation map: the batched path let NaN through while
    # the single one clamped it; both now give +1e9 for NaN and ±1e9 for ±inf
    core = FlutterCore(2, observation="full")
    core.reset_one(0, seeding.np_random(0)[0])
    core.reset_one(1, seeding.np_random(1)[0])
    core.per_copy.v[:, 0] = np.nan
    core.per_copy.v[:, 1] = np.inf
    core.per_copy.v[:, 2] = -np.inf
    batch, one = core.observe()[0], core.observe1()
    np.testing.assert_array_equal(batch, one)
    assert batch[0] == OBS_BOUND and batch[1] == OBS_BOUND and batch[2] == -OBS_BOUND
    assert np.all(np.isfinite(batch))


def test_core_state_round_trip_continues_identically():
    kw = dict(mach=Choice(0.7, 0.9), qbar_ratio=Uniform(1.2, 1.8))
    a = FlutterCore(3, **kw)
    for i in range(3):
        a.reset_one(i, seeding.np_random(10 + i)[0])
    for _ in range(300):  # past a noise block
        a.step(np.full(3, 0.1))
    st = a.get_state()
    b = FlutterCore(3, **kw)
    b.set_state(st)
    for _ in range(50):
        oa, ob = a.step(np.full(3, -0.2)), b.step(np.full(3, -0.2))
        np.testing.assert_array_equal(oa["tip"], ob["tip"])
    np.testing.assert_array_equal(a.observe(), b.observe())


# -- the configuration ---------------------------------------------------------------------------

def test_explicit_distributions_and_their_shorthands():
    cfg = EnvConfig.from_kwargs(mach=Choice(0.7, 0.9), qbar_ratio=Uniform(1.2, 1.8))
    short = EnvConfig.from_kwargs(mach=[0.7, 0.9], qbar_ratio=(1.2, 1.8))
    assert cfg.mach == short.mach == Choice(0.7, 0.9) and cfg.qbar_ratio == short.qbar_ratio == Uniform(1.2, 1.8)
    # a JSON record reads back as the distribution that was written
    again = EnvConfig.from_kwargs(**cfg.to_json())
    assert again.mach == cfg.mach and again.qbar_ratio == cfg.qbar_ratio
    rng1, rng2 = np.random.default_rng(3), np.random.default_rng(3)
    assert [cfg.draw(rng1) for _ in range(5)] == [again.draw(rng2) for _ in range(5)]
    with pytest.raises(FlutterInputError, match="unknown environment argument.*bogus.*valid: wing"):
        EnvConfig.from_kwargs(bogus=1)


def test_training_records_a_choice_as_a_choice():
    # Pins a bug fixed here: training turned any two-element list for mach or qbar_ratio into
    # a (low, high) range, so env_kwargs={"mach": [0.7, 0.9]} trained on Mach 0.7-0.9 uniform
    cfg = new_run_config("ppo", "partial", 1024, 0, 2, None, {"mach": [0.7, 0.9], "qbar_ratio": (1.2, 1.8)},
                         512, 2, 0.5, 512)
    assert cfg["env_kwargs"]["mach"] == {"choice": [0.7, 0.9]}
    assert cfg["env_kwargs"]["qbar_ratio"] == {"uniform": [1.2, 1.8]}
    env = gym.make("FlutterSuppression-v0", **cfg["env_kwargs"])
    seen = {env.reset(seed=s)[1]["mach"] for s in range(8)}
    assert seen == {0.7, 0.9}
