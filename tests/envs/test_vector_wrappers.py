"""The Gymnasium twin with Gymnasium's own vector wrappers and conventions.

References: Gymnasium 1.x's vector API (``metadata["autoreset_mode"]``, next-step autoreset,
infos as arrays with ``_`` masks) and N single environments seeded seed + i.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import flutter_env  # noqa: F401 - registers the environment
from flutter_env._validate import FlutterInputError


def _single(seed, actions, **kw):
    env = gym.make("FlutterSuppression-v0", **kw)
    obs, _ = env.reset(seed=seed)
    rec, flags = [obs], []
    reset_next = False
    for a in actions:
        if reset_next:  # next-step autoreset: the step after an ending is a reset
            obs, _ = env.reset()
            rec.append(obs)
            flags.append((0.0, False, False))
            reset_next = False
            continue
        obs, r, te, tr, _ = env.step(np.array([a], dtype=np.float32))
        rec.append(obs)
        flags.append((r, te, tr))
        reset_next = te or tr
    return np.array(rec), flags


def test_next_step_autoreset_reproduces_single_envs():
    n, steps, seed = 3, 300, 4
    kw = dict(qbar_ratio=1.6, max_episode_steps=120)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(steps, n))
    singles = [_single(seed + i, actions[:, i], **kw) for i in range(n)]
    venv = gym.make_vec("FlutterSuppression-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=seed)
    ended = 0
    for k in range(steps):
        obs, r, te, tr, info = venv.step(actions[k][:, None].astype(np.float32))
        for i, (rec, flags) in enumerate(singles):
            np.testing.assert_allclose(obs[i], rec[k + 1], rtol=1e-10, atol=1e-12)
            assert r[i] == pytest.approx(flags[k][0], rel=1e-10, abs=1e-12)
            assert (te[i], tr[i]) == flags[k][1:]
            ended += te[i] or tr[i]
        for key in ("mach", "qbar_ratio", "delta", "tip_deflection"):
            assert info[key].shape == (n,) and info[f"_{key}"].all()
    assert ended >= n


@pytest.mark.parametrize("wrapper", ["NormalizeObservation", "TransformObservation", "DtypeObservation",
                                     "RecordEpisodeStatistics", "ClipReward"])
def test_gymnasium_vector_wrappers(wrapper):
    from gymnasium.wrappers import vector as vw

    venv = gym.make_vec("FlutterSuppression-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        max_episode_steps=60)
    space = venv.single_observation_space
    make = {"NormalizeObservation": lambda e: vw.NormalizeObservation(e),
            "TransformObservation": lambda e: vw.TransformObservation(e, lambda o: o * 2.0, e.observation_space),
            "DtypeObservation": lambda e: vw.DtypeObservation(e, np.float64),
            "RecordEpisodeStatistics": lambda e: vw.RecordEpisodeStatistics(e),
            "ClipReward": lambda e: vw.ClipReward(e, -1.0, 1.0)}[wrapper]
    env = make(venv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, space.shape[0])
    for _ in range(150):
        obs, r, te, tr, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs))
    if wrapper == "RecordEpisodeStatistics":
        assert "episode" in info or len(env.return_queue) > 0


def test_same_step_mode_and_bad_mode():
    venv = gym.make_vec("FlutterSuppression-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        autoreset_mode="same_step", max_episode_steps=5)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    venv.reset(seed=0)
    for _ in range(5):
        *_, info = venv.step(np.zeros((2, 1), dtype=np.float32))
    assert info["_final_obs"].all()
    with pytest.raises(FlutterInputError, match="autoreset_mode"):
        gym.make_vec("FlutterSuppression-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     autoreset_mode="later")


def test_torchrl_gym_wrapper():
    # torchrl's GymWrapper takes same-step (or disabled) autoreset
    torchrl_envs = pytest.importorskip("torchrl.envs")
    venv = gym.make_vec("FlutterSuppression-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        max_episode_steps=50, autoreset_mode="same_step")
    env = torchrl_envs.GymWrapper(venv)
    td = env.rollout(20)
    assert td.batch_size[0] == 2


@pytest.mark.parametrize("obs,name", [("partial", "lqr-partial"), ("sensors", "lqg-sensors")])
def test_unit_observation_scale_changes_nothing_but_units(obs, name):
    # Reference: the same law on the same gust records in SI units and in units of the
    # reference rms: the same commands (to float32 precision) and the same linearised loop;
    # the unit observation is the SI one over the stated scale
    from agents.certificate import certify
    from agents.controllers.registry import make_controller
    from flutter_env.envs.sb3 import flutter_vec_env
    from flutter_env.wings import NEWSOM

    law = make_controller(name, NEWSOM, 0.9)
    runs = []
    for sc in ("si", "unit"):
        v = flutter_vec_env(2, seed=0, observation=obs, obs_scale=sc)
        o = v.reset()
        b = law.for_env(v)
        st, acts, seen = None, [], [o]
        for _ in range(200):
            a, st = b.predict(o, st, None)
            acts.append(a)
            o, *_ = v.step(a)
            seen.append(o)
        runs.append((np.array(acts), certify(b, v.core).max_abs_eig, np.array(seen), v.core.obs_map.unit))
    (a_si, mu_si, o_si, _), (a_u, mu_u, o_u, unit) = runs
    np.testing.assert_allclose(a_u, a_si, atol=1e-6)
    assert mu_u == pytest.approx(mu_si, rel=1e-12)
    # (the float32 actions differ in the last bit, which the unstable wing amplifies a little)
    np.testing.assert_allclose(o_u * unit, o_si, rtol=5e-3, atol=1e-6 * float(unit.max()))
    # a stabilised wing in 1 m/s of gust reads about ±1: the per-entry rms lies within 0.3-3
    rms = np.sqrt(np.mean(o_u[50:] ** 2, axis=(0, 1)))
    assert np.all((rms > 0.3) & (rms < 3.0)), rms


def test_bad_obs_scale():
    from flutter_env.envs import FlutterSuppressionEnv

    with pytest.raises(FlutterInputError, match="obs_scale"):
        FlutterSuppressionEnv(obs_scale="normalised")


def test_vector_env_checks():
    # Reference: the checks gymnasium.utils.env_checker makes of a single environment, made of
    # the vector one: spaces, dtypes, seeding determinism, infos, close
    venv = gym.make_vec("FlutterSuppression-v0", num_envs=3, vectorization_mode="vector_entry_point")
    assert venv.num_envs == 3
    obs, info = venv.reset(seed=7)
    assert obs.dtype == venv.single_observation_space.dtype and obs in venv.observation_space
    assert isinstance(info, dict)
    a = venv.action_space.sample()
    o1, r, te, tr, inf = venv.step(a)
    assert o1 in venv.observation_space and r.dtype == np.float64 and te.dtype == bool and tr.dtype == bool
    assert r.shape == te.shape == tr.shape == (3,)
    again = gym.make_vec("FlutterSuppression-v0", num_envs=3, vectorization_mode="vector_entry_point")
    o2, _ = again.reset(seed=7)
    np.testing.assert_array_equal(o2, obs)
    np.testing.assert_array_equal(again.step(a)[0], o1)
    venv.close()
    again.close()


def test_the_twin_renders_copy_frames_for_video_recorders():
    # Reference: Gymnasium's vector convention (render() a sequence of num_envs frames, what its
    # RecordVideo reads) and stable-baselines3's get_images (VecVideoRecorder); the frame of
    # copy 0 equals the single environment's on the same seed
    from collections.abc import Sequence

    import gymnasium as gym

    from flutter_env.envs.sb3 import flutter_vec_env

    v = gym.make_vec("FlutterSuppression-v0", num_envs=3, vectorization_mode="vector_entry_point",
                     render_mode="rgb_array")
    single = gym.make("FlutterSuppression-v0", render_mode="rgb_array")
    v.reset(seed=4)
    single.reset(seed=4)
    for _ in range(20):
        v.step(np.zeros((3, 1), np.float32))
        single.step(np.zeros(1, np.float32))
    frames = v.render()
    assert isinstance(frames, Sequence) and len(frames) == 3
    assert frames[0].shape == (400, 640, 3) and frames[0].dtype == np.uint8
    np.testing.assert_array_equal(frames[0], single.render())
    assert v.metadata["render_fps"] == single.metadata["render_fps"] == 50
    sv = flutter_vec_env(2, seed=0, render_mode="rgb_array")
    sv.reset()
    assert sv.render_mode == "rgb_array" and sv.get_images()[0].shape == (400, 640, 3)
    with pytest.raises(ValueError, match="render_mode of the batched twin"):
        flutter_vec_env(2, render_mode="human")


def test_human_render_keeps_one_window():
    # Reference: matplotlib's own figure registry; the window is made once and updated in place
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.close("all")
    env = gym.make("FlutterSuppression-v0", render_mode="human")
    env.reset(seed=0)
    for _ in range(35):
        env.step(np.zeros(1, np.float32))
    assert len(plt.get_fignums()) == 1
    env.close()
    assert not plt.get_fignums()
