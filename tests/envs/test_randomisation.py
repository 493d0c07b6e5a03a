"""Domain randomisation of the actuator and sensors (the learned-ladder issue): authority,
lag and accelerometer noise drawn per episode, and what an authority factor means."""

import math

import gymnasium as gym
import numpy as np
import pytest

import flutter_env  # noqa: F401  (registers FlutterSuppression-v0)
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.sb3 import flutter_vec_env
from flutter_env.evaluation.distributions import Uniform

DR = dict(authority=(0.8, 1.2), actuator_lag=(0.0, 0.01), sensor_noise=(0.0, 0.05), observation="sensors",
          qbar_ratio=1.5, max_episode_steps=120)


def _single(seed, actions, **kw):
    env = gym.make("FlutterSuppression-v0", **kw)
    obs, info = env.reset(seed=seed)
    rec, infos = [obs], [info]
    for a in actions:
        obs, r, te, tr, info = env.step(np.array([a], dtype=np.float32))
        if te or tr:
            obs, info = env.reset()
            infos.append(info)
        rec.append(obs)
    return np.array(rec), infos


def test_draws_lie_in_their_ranges_and_vary_per_episode():
    env = gym.make("FlutterSuppression-v0", **DR)
    seen = []
    for s in range(8):
        _, info = env.reset(seed=s)
        assert 0.8 <= info["authority"] <= 1.2 and 0.0 <= info["actuator_lag"] <= 0.01
        assert 0.0 <= info["sensor_noise"] <= 0.05
        seen.append((info["authority"], info["actuator_lag"], info["sensor_noise"]))
    assert len(set(seen)) == 8
    # the laws are designed for the distribution's mean (and the reward scaled by it)
    cfg = EnvConfig.from_kwargs(**{k: v for k, v in DR.items() if k != "max_episode_steps"})
    assert cfg.nominal_authority == pytest.approx(1.0) and cfg.nominal_lag == pytest.approx(0.005)
    assert cfg.randomised_actuator and not EnvConfig().randomised_actuator


def test_batched_twin_reproduces_single_env_with_draws():
    # Reference: single environments seeded seed + i (step1's scalar path against the
    # batched path with per-copy actuators), through several resets and new draws
    n, steps, seed = 3, 300, 4
    actions = np.random.default_rng(1).uniform(-1.1, 1.1, size=(steps, n))
    singles = [_single(seed + i, actions[:, i], **DR)[0] for i in range(n)]
    venv = flutter_vec_env(n, seed=seed, **DR)
    obs = venv.reset()
    np.testing.assert_allclose(obs, np.stack([s[0] for s in singles]), rtol=1e-10, atol=1e-12)
    for k in range(steps):
        obs, _, _, _ = venv.step(actions[k][:, None].astype(np.float32))
        for i, s in enumerate(singles):
            np.testing.assert_allclose(obs[i], s[k + 1], rtol=1e-6, atol=1e-9)


def test_no_randomisation_draws_nothing():
    # the random stream of a configuration without draws is the one it always had: the
    # episode's condition, then its gust state (same trajectory with authority = 1 given)
    a = _single(3, np.full(60, 0.2), qbar_ratio=1.5)[0]
    b = _single(3, np.full(60, 0.2), qbar_ratio=1.5, authority=1.0, actuator_lag=0.0, sensor_noise=0.0)[0]
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("actuator", ["ideal", "limited"])
def test_authority_limits_travel_and_rate_not_the_command_scale(actuator):
    # Reference (analytic): an actuator of authority k keeps the rated command scale δ_c and
    # saturates at k δ_max and k δ̇_max: δ = clip(δ_c a, ±k δ_max)
    nominal = FlutterCore(1, actuator=actuator, qbar_ratio=1.5)
    weak = FlutterCore(1, actuator=actuator, qbar_ratio=1.5, authority=0.5)
    dc, dmax, rmax, dt = nominal.position_limit, nominal.position_limit, nominal.rate_limit, nominal.dt
    assert weak.command_scale == pytest.approx(dc) and weak.position_limit == pytest.approx(0.5 * dmax)
    for core in (nominal, weak):
        core.reset_one(0, np.random.default_rng(0))
    small = 0.2 * min(1.0, rmax * dt / dmax)  # a step inside every limit
    for core in (nominal, weak):
        core.step(np.array([small]))
    assert weak.delta[0] == pytest.approx(nominal.delta[0], rel=1e-12)  # same gain
    for _ in range(int(2 * dmax / (rmax * dt)) + 5 if actuator == "limited" else 1):
        weak.step(np.array([1.0]))
    assert weak.delta[0] == pytest.approx(0.5 * dmax, rel=1e-12)  # travel × 0.5
    if actuator == "limited":
        weak.reset_one(0, np.random.default_rng(0))
        weak.step(np.array([1.0]))
        assert weak.delta_rate[0] == pytest.approx(0.5 * rmax, rel=1e-9)  # rate × 0.5


def test_authority_is_the_same_actuator_as_scaled_limits_for_a_linear_law():
    # Second method: authority 0.7 and the limits given as 0.7 × (12 deg, 1200 deg/s) are
    # the same actuator for a law that commands deflections (δ = clip(u, ±δ_max) either way;
    # equal to the rounding of a = u / δ_c, float32 observations)
    from agents.controllers.registry import make_controller
    from flutter_env.evaluation.runs import run_episodes
    from flutter_env.wings import get_wing

    law = make_controller("lqr-partial", get_wing("newsom"), 0.9)
    a = run_episodes(law, {"authority": 0.7}, episodes=4, duration=3.0, seed=7)
    b = run_episodes(law, {"limits": (8.4, 840.0)}, episodes=4, duration=3.0, seed=7)
    assert a["survival_rate"] == b["survival_rate"] > 0
    assert a["limit_fraction"] == pytest.approx(b["limit_fraction"], abs=1e-3)
    assert a["td_rms_delta_deg_per_mps"] == pytest.approx(b["td_rms_delta_deg_per_mps"], rel=1e-6)


def test_checkpoint_state_restores_the_draws():
    a = flutter_vec_env(2, seed=9, **DR)
    a.reset()
    acts = np.random.default_rng(2).uniform(-1, 1, size=(250, 2, 1)).astype(np.float32)
    for k in range(100):
        a.step(acts[k])
    state = a.get_state()
    b = flutter_vec_env(2, seed=0, **DR)
    b.reset()
    b.set_state(state)
    np.testing.assert_array_equal(b.core.per_copy.draws, a.core.per_copy.draws)
    for k in range(100, 250):
        oa = a.step(acts[k])[0]
        ob = b.step(acts[k])[0]
        np.testing.assert_array_equal(oa, ob)


@pytest.mark.parametrize("kwargs, needle", [
    ({"authority": 0.0}, r"authority must lie in \[0.05, 10\], got 0"),
    ({"authority": (1.2, 0.8)}, "authority range needs low <= high"),
    ({"actuator_lag": (0.0, 20.0)}, r"actuator_lag must lie in \[0, 10\] s, got 20"),
    ({"sensor_noise": [-0.1, 0.05]}, "sensor_noise must lie in"),
])
def test_bad_randomisation_is_refused(kwargs, needle):
    with pytest.raises(FlutterInputError, match=needle):
        EnvConfig.from_kwargs(**kwargs)


def test_sweep_train_split_randomise():
    from benchmarks.studies.sweep import train_split

    env = train_split((1.0, 1.6), ["authority", "noise"])
    assert env["qbar_ratio"] == {"uniform": [1.0, 1.6]} and env["authority"] == {"uniform": [0.8, 1.2]}
    assert env["sensor_noise"] == {"uniform": [0.0, 0.05]} and "actuator_lag" not in env
    assert EnvConfig.from_kwargs(**env).authority == Uniform(0.8, 1.2)
    valid = "authority, lag, noise, loop_gain, loop_delay"
    with pytest.raises(FlutterInputError, match=f"randomise: unknown name 'gain'; valid: {valid}"):
        train_split(None, ["gain"])
    assert math.isclose(train_split(None, {"lag": (0.0, 0.02)})["actuator_lag"]["uniform"][1], 0.02)


def test_sweep_robust_randomisation_is_the_shipped_robust_runs_environment():
    # Reference: the environment arguments ppo-partial-robust was trained on (its config.json,
    # written by `flutter-bench train --env-kwarg loop_gain=0.85:1.2 --env-kwarg loop_delay=0|1`)
    import json

    from agents.controllers.registry import POLICY_DIR
    from benchmarks.studies.sweep import train_split

    shipped = json.loads((POLICY_DIR / "ppo-partial-robust" / "config.json").read_text())["env_kwargs"]
    env = train_split(None, ["loop_gain", "loop_delay"])
    assert {"observation": "partial", **env} == shipped
    assert train_split(None, {"loop_delay": (0, 2)})["loop_delay"] == [0, 1, 2]
    with pytest.raises(FlutterInputError, match="loop_delay must be whole steps 0 <= LOW <= HIGH, got 0.5:1"):
        train_split(None, {"loop_delay": (0.5, 1)})



def test_curriculum_widens_after_survival_and_resumes_exactly(tmp_path):
    # Reference: the uninterrupted run (the stage is rebuilt from evaluations.jsonl on
    # resume, so the parameters agree bit for bit); an evaluation of 0.1 s survives, so the
    # first one widens the q̄ ratio from 1.5 to the run's range, and only later ones may
    # make best/
    import json

    from training_helpers import TINY  # tests/training_helpers.py

    from agents.controllers.learned import load_learned
    from agents.learners.train import train

    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY)
    kw = dict(obs="partial", seed=2, config=cfg, eval_every=1024, eval_episodes=2, eval_duration=0.1,
              checkpoint_every=1024, progress=False, curriculum={"qbar_ratio": 1.5, "survival": 0.5},
              env_kwargs={"qbar_ratio": (1.0, 2.0)})
    full = train(out=tmp_path / "full", **kw)
    assert full["curriculum_widened_at"] == 1024
    rows = [json.loads(x) for x in (tmp_path / "full" / "evaluations.jsonl").read_text().splitlines()]
    # the periodic ones (1024: fixed, 2048: wide) and the end's (best/ only ever an evaluated policy)
    assert [r["stage"] for r in rows] == ["fixed", "wide", "wide"] and rows[-1]["timesteps"] == full["timesteps"]
    best = json.loads((tmp_path / "full" / "best_score.json").read_text())
    assert best["evaluation"]["timesteps"] > 1024
    train(out=tmp_path / "part", _stop_at=2048, **kw)
    resumed = train(resume=tmp_path / "part", progress=False)
    assert resumed["curriculum_widened_at"] == 1024
    a, b = load_learned(tmp_path / "full" / "final"), load_learned(tmp_path / "part" / "final")
    for va, vb in zip(a.policy.state_dict().values(), b.policy.state_dict().values()):
        np.testing.assert_array_equal(va.numpy(), vb.numpy())


def test_curriculum_and_redraw_bad_input():
    from agents.learners.run_config import check_curriculum

    with pytest.raises(FlutterInputError, match=r"curriculum survival must lie in \(0, 1\], got 0"):
        check_curriculum({"qbar_ratio": 1.5, "survival": 0.0}, {})
    with pytest.raises(FlutterInputError, match="qbar_ratio must lie in"):
        check_curriculum({"qbar_ratio": 80.0, "survival": 0.5}, {})
    with pytest.raises(FlutterInputError, match="curriculum must be"):
        check_curriculum({"qbar": 1.5}, {})
    core = FlutterCore(1, qbar_ratio=(1.0, 2.0))
    with pytest.raises(FlutterInputError, match="redraw changes only mach and qbar_ratio, got gust"):
        core.redraw(gust="none")
    core.redraw(qbar_ratio=1.5)
    core.reset_one(0, np.random.default_rng(0))
    assert core.per_copy.qbar_ratio[0] == pytest.approx(1.5)
