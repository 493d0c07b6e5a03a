"""The Gymnasium environment and its batched twin (the environment issue)."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import flutter_env  # noqa: F401  (registers FlutterSuppression-v0)
from agents.controllers.linear import design_law
from flutter_env._validate import FlutterInputError
from flutter_env.analysis.gust import GustSpec
from flutter_env.analysis.spectral import default_band, rms_eq17, rms_sampled
from flutter_env.envs import FlutterSuppressionEnv
from flutter_env.envs.sb3 import flutter_vec_env


@pytest.mark.parametrize("obs", ["full", "partial", "sensors"])
def test_env_checkers_pass_without_warnings(obs):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("FlutterSuppression-v0", observation=obs, render_mode="rgb_array").unwrapped)
        # a raw environment has no spec to re-make it in other render modes: rendering is
        # checked above through gym.make
        check_env(FlutterSuppressionEnv(observation=obs), skip_render_check=True)
        sb3_check_env(FlutterSuppressionEnv(observation=obs))
        sb3_check_env(gym.make("FlutterSuppression-v0", observation=obs))


def _single_rollout(seed, actions, **kw):
    env = gym.make("FlutterSuppression-v0", **kw)
    obs, _ = env.reset(seed=seed)
    rec = [obs]
    rews, terms, truncs = [], [], []
    for a in actions:
        obs, r, te, tr, _ = env.step(np.array([a], dtype=np.float32))
        rews.append(r)
        terms.append(te)
        truncs.append(tr)
        if te or tr:
            obs, _ = env.reset()
        rec.append(obs)
    return np.array(rec), np.array(rews), np.array(terms), np.array(truncs)


def test_batched_twin_reproduces_single_env():
    # Reference: N single environments seeded seed + i (Gymnasium's vector convention),
    # through divergence (auto-reset) and truncation
    n, steps, seed = 3, 400, 11
    kw = dict(qbar_ratio=1.5, max_episode_steps=250)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.2, 1.2, size=(steps, n))
    singles = [_single_rollout(seed + i, actions[:, i], **kw) for i in range(n)]
    venv = flutter_vec_env(n, seed=seed, **kw)
    obs = venv.reset()
    gvec = gym.make_vec("FlutterSuppression-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        autoreset_mode="same_step", **kw)
    gobs, _ = gvec.reset(seed=seed)
    np.testing.assert_allclose(obs, np.stack([s[0][0] for s in singles]), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(gobs, obs)
    ended = 0
    for k in range(steps):
        a = actions[k][:, None].astype(np.float32)
        obs, rew, done, infos = venv.step(a)
        gobs, grew, gterm, gtrunc, ginfo = gvec.step(a)
        for i, s in enumerate(singles):
            np.testing.assert_allclose(obs[i], s[0][k + 1], rtol=1e-10, atol=1e-12)
            assert rew[i] == pytest.approx(s[1][k], rel=1e-6)  # VecEnv rewards are float32
            assert grew[i] == pytest.approx(s[1][k], rel=1e-10, abs=1e-12)
            assert done[i] == (s[2][k] or s[3][k]) and gterm[i] == s[2][k] and gtrunc[i] == s[3][k]
            if done[i]:
                ended += 1
                assert "terminal_observation" in infos[i]
                assert infos[i]["TimeLimit.truncated"] == bool(s[3][k])
        np.testing.assert_allclose(gobs, obs)
    assert ended >= n  # every copy ended at least once (divergence or time limit)


def test_same_seed_same_trajectory_and_nan_action():
    a = _single_rollout(5, np.full(50, 0.3))
    b = _single_rollout(5, np.full(50, 0.3))
    np.testing.assert_array_equal(a[0], b[0])
    env = gym.make("FlutterSuppression-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0], dtype=np.float32))
    assert info["clipped_actions"] == 1 and info["delta"] > 0


def _lqr_td(name, obs_mode, n=32, steps=10000, warm=1000):
    venv = flutter_vec_env(n, seed=123, actuator="ideal", observation=obs_mode, max_episode_steps=10**7)
    obs = venv.reset()
    model = venv.core.model(0.9)
    law = design_law(name, model)
    bound = law.bind(venv.observation_layout(), venv.position_limit)
    acc = np.zeros((2, n))
    for k in range(steps):
        obs, _, done, _ = venv.step(bound.predict(obs)[0])
        assert not done.any()
        if k >= warm:
            acc += np.stack([venv.core.delta, venv.core.delta_rate]) ** 2
    per = np.sqrt(acc / (steps - warm))
    td = np.sqrt(np.mean(per**2, axis=1))
    ci = 1.96 * per.std(axis=1, ddof=1) / math.sqrt(n)
    ss = model.state_space(law.qbar)
    band = default_band(model.structure.natural_frequencies)
    g = GustSpec("von_karman", ss.velocity, band=band)
    fd = rms_eq17(ss, law.gains, ["delta", "delta_rate"], g, band)
    return td, ci, np.array(fd.rms), rms_sampled(ss, law.gains, g, venv.core.dt)


def test_lqr_full_state_survives_and_matches_frequency_domain():
    # Reference: Eq. 17 (continuous time).  32 episodes of 20 s at the design point, ideal
    # actuator: all survive; rms δ and δ̇ within 5 % (95 % confidence half-width ≈ 2 %)
    td, ci, fd, _ = _lqr_td("lqr-full", "full")
    assert np.all(np.abs(td / fd - 1) < 0.05), (td, fd, ci)


def test_lqr_partial_state_survives_and_matches_sampled_loop():
    # Reference: the sampled-data loop's rms (discrete Lyapunov) — the continuous Eq. 17 value
    # is 8.4 % higher because the partial-state law's flutter mode keeps only ζ ≈ 0.015 on
    # this wing and the 2 ms hold shifts it (see tests/analysis/test_lqr.py); δ̇ is compared with Eq. 17
    # (its finite-difference estimate is what the environment reports)
    td, ci, fd, sampled = _lqr_td("lqr-partial", "partial")
    assert td[0] == pytest.approx(sampled, rel=0.05), (td, sampled, ci)
    assert td[1] == pytest.approx(fd[1], rel=0.10), (td, fd, ci)


@pytest.mark.parametrize("ratio, diverges", [(1.5, True), (0.8, False)])
def test_open_loop_diverges_above_flutter_only(ratio, diverges):
    # Reference: the open-loop root locus (flutter at q̄_F): unstable at 1.5 q̄_F, stable at 0.8
    venv = flutter_vec_env(8, seed=3, qbar_ratio=ratio, max_episode_steps=5000)
    venv.reset()
    ended = np.zeros(8, dtype=bool)
    terminated = np.zeros(8, dtype=bool)
    for _ in range(5000):
        _, _, done, infos = venv.step(np.zeros((8, 1), dtype=np.float32))
        for i in np.flatnonzero(done & ~ended):
            ended[i] = True
            terminated[i] = not infos[i]["TimeLimit.truncated"]
        if ended.all():
            break
    assert terminated.all() if diverges else (ended.all() and not terminated.any())


@pytest.mark.parametrize("kwargs, needle", [
    ({"mach": 1.0}, "mach must lie in"),
    ({"qbar_ratio": 0.0}, "qbar_ratio must be > 0"),
    ({"gust_intensity": -1.0}, "gust_intensity must be >= 0"),
    ({"wing": "boeing"}, "unknown wing 'boeing'"),
    ({"observation": "pixels"}, "observation must be one of"),
    ({"gust": "kaimal"}, "gust must be one of"),
    ({"dt": 0.01}, "dt = 0.01 s is too coarse"),
    ({"actuator": "hydraulic"}, "actuator must be one of"),
])
def test_bad_kwargs_fail_at_construction(kwargs, needle):
    with pytest.raises(FlutterInputError, match=needle):
        gym.make("FlutterSuppression-v0", **kwargs)


def test_domain_randomisation_and_fixed_evaluation_value():
    env = gym.make("FlutterSuppression-v0", qbar_ratio=(1.2, 1.8), mach=[0.7, 0.9])
    seen = set()
    for s in range(6):
        _, info = env.reset(seed=s)
        assert info["qbar_ratio"] >= 1.2 and info["qbar_ratio"] <= 1.8
        seen.add(info["mach"])
    assert seen == {0.7, 0.9}
    _, info = env.reset(seed=0, options={"qbar_ratio": 1.5, "mach": 0.9})
    assert info["qbar_ratio"] == pytest.approx(1.5) and info["mach"] == 0.9


def test_limits_scaled_by_activity_and_render():
    # Reference: the paper's 12 deg / 1200 deg/s; on a wing whose activity is not the
    # paper's (newsom-air, about 1/50 of it) 'auto' scales them, on newsom it keeps them
    env = FlutterSuppressionEnv(render_mode="rgb_array", wing="newsom-air")
    s = env.activity_scale
    assert not s.is_paper_scale
    assert math.degrees(env.position_limit) == pytest.approx(12.0 * s.delta)
    assert math.degrees(env.rate_limit) == pytest.approx(1200.0 * s.rate)
    assert math.degrees(FlutterSuppressionEnv(limits="paper", wing="newsom-air").position_limit) == pytest.approx(12.0)
    env = FlutterSuppressionEnv(render_mode="rgb_array")
    assert env.activity_scale.is_paper_scale
    assert math.degrees(env.position_limit) == pytest.approx(12.0)
    env.reset(seed=0)
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    # rate-limited actuator: δ ramps at the rate limit toward the command
    assert info["delta"] <= 0.5 * env.position_limit + 1e-12
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0


def test_evaluate_time_domain_keys(capsys):
    import json

    from benchmarks.cli import main

    assert main(["evaluate", "--controller", "lqr-full", "--episodes", "4", "--duration", "2", "--actuator", "ideal",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("survival_rate", "td_rms_delta_deg_per_mps", "td_rms_delta_rate_deg_s_per_mps",
                "td_rms_delta_ci_low", "td_rms_delta_rate_ci_high", "limit_fraction",
                "mean_return", "peak_delta_deg", "rms_delta_deg_per_mps"):
        assert key in out
    assert out["survival_rate"] == 1.0 and out["limit_fraction"] == 0.0
    lo, hi = out["td_rms_delta_ci_low"], out["td_rms_delta_ci_high"]
    assert lo <= out["td_rms_delta_deg_per_mps"] <= hi * 1.2
    # same seed, same numbers (the process's peak memory, a measurement of the process and not of
    # the result, grows with whatever ran before in it)
    assert main(["evaluate", "--controller", "lqr-full", "--episodes", "4", "--duration", "2", "--actuator", "ideal",
                 "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    for o in (out, again):
        o["engine"].pop("peak_rss_bytes")
    assert again == out


@pytest.mark.parametrize("mode, scale", [("partial", None), ("full", None), ("sensors", None), ("partial", "unit")])
def test_single_observation_is_the_batched_one_at_and_beyond_the_bound(mode, scale):
    # Reference: the batched ObservationMap.observe (a second method inside the project): the
    # single path's float32 roundings, its bound and its NaN / ±inf handling are the same
    from flutter_env.envs.observation import OBS_BOUND, ObservationMap

    rng = np.random.default_rng(3)
    n = 5
    rows = rng.normal(size=(3, n)) if mode == "sensors" else np.zeros((0, n))
    dim = ObservationMap(mode, n, rows).dim
    om = ObservationMap(mode, n, rows, None if scale is None else rng.uniform(0.1, 10.0, dim))
    z = rng.normal(size=(6, 3 * n + 4))  # rows 0-3 within the bound but for one entry each
    z[5] *= 10.0 ** rng.integers(-3, 12, size=3 * n + 4)
    z[1, 2 * n] = np.nan
    z[2, 2 * n + 1] = np.inf
    z[3, n + 1] = -np.inf
    z[4, :] = 0.999999 * OBS_BOUND
    delta, rate = rng.normal(size=6), rng.normal(size=6)
    rate[5] = 3e10
    batched = om.observe(z[:, :3 * n], delta, rate)
    for i in range(6):
        single = om.observe_one(z[i], delta[i], rate[i])
        assert single.dtype == np.float32
        np.testing.assert_array_equal(single, batched[i])
    assert np.abs(batched).max() <= OBS_BOUND
