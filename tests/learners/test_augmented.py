"""Learned laws with memory (a history of observations and actions) and the residual hybrid on
a classical law: their linearisations, the training wrapper against the law, exact resume and
the refusals (agents/controllers/augmented.py, agents/learners/augment_env.py)."""

from __future__ import annotations

import numpy as np
import pytest
from training_helpers import TINY, assert_resume_exact  # tests/training_helpers.py

from agents.controllers.augmented import Augmentation, HistoryLaw, ResidualLaw, history_linearization
from agents.controllers.interface import LinearizedController
from agents.controllers.registry import load_law
from agents.learners.augment_env import AugmentedVecEnv
from agents.learners.run_config import TrainConfig
from flutter_env._validate import FlutterInputError
from flutter_env.envs.sb3 import FlutterVecEnv


class LinearPolicy:
    """A policy a = J f (no clipping at the amplitudes used): its linearisation is J exactly."""

    observation = "partial"
    env_kwargs: dict = {}
    name = "linear"

    def __init__(self, J: np.ndarray):
        self.J = np.asarray(J, dtype=np.float64).reshape(1, -1)
        self.obs_mean = np.zeros(self.J.shape[1])

    def predict(self, f, state=None, episode_start=None, deterministic=True):
        return (np.asarray(f, dtype=np.float64) @ self.J.T).astype(np.float32), state

    def linearize(self, n: int) -> LinearizedController:
        assert n == self.J.shape[1]
        return LinearizedController.static(self.J)


def _simulate_linear(lin: LinearizedController, obs: np.ndarray) -> np.ndarray:
    x = np.zeros(lin.A.shape[0])
    out = []
    for o in obs:
        out.append(float(lin.C[0] @ x + lin.D[0] @ o))
        x = lin.A @ x + lin.B @ o
    return np.array(out)


def test_history_linearisation_reproduces_the_law_step_by_step():
    # Reference: the law itself (a second method): a linear policy on the history features
    # run by predict for 40 steps of random observations equals the linearised (A, B, C, D)
    # run on the same sequence, to float32 rounding
    rng = np.random.default_rng(0)
    m, k = 5, 4
    J = rng.normal(size=(1, k * m + k - 1)) * 0.05
    law = HistoryLaw(LinearPolicy(J), Augmentation(history=k))
    obs = rng.normal(size=(40, m)) * 0.1
    state, acts = None, []
    for t, o in enumerate(obs):
        a, state = law.predict(o[None, :], state, np.array([t == 0]))
        acts.append(float(a[0, 0]))
    lin = history_linearization(J, k, m)
    assert lin.A.shape == ((k - 1) * (m + 1),) * 2
    np.testing.assert_allclose(acts, _simulate_linear(lin, obs), rtol=1e-5, atol=1e-6)


def test_residual_linearisation_reproduces_the_law_on_lqg_gust():
    # Reference: the law itself: lqg-gust plus a linear correction of authority 0.2, run by
    # predict on 60 steps of small random accelerometer readings, equals its linearisation
    # (A_b, B_b, (1 + εJ_a) C_b, (1 + εJ_a) D_b + εJ_o)
    env = FlutterVecEnv(1, seed=0, observation="sensors")
    base = load_law("lqg-gust", env)
    m = env.observation_space.shape[0]
    rng = np.random.default_rng(1)
    J = rng.normal(size=(1, m + 1)) * 0.1
    law = ResidualLaw(LinearPolicy(J), Augmentation(residual="lqg-gust", authority=0.2), base).for_env(env)
    obs = rng.normal(size=(60, m)) * 1e-3
    state, acts = None, []
    for t, o in enumerate(obs):
        a, state = law.predict(o[None, :], state, np.array([t == 0]))
        acts.append(float(a[0, 0]))
    np.testing.assert_allclose(acts, _simulate_linear(law.linearize(m), obs), rtol=1e-4, atol=1e-7)


@pytest.mark.parametrize("aug,obs", [(Augmentation(history=3), "partial"),
                                     (Augmentation(residual="lqg-gust", authority=0.3), "sensors")])
def test_training_wrapper_hands_the_policy_what_the_law_computes(aug, obs):
    # Reference: the evaluation law on the raw observations.  The training wrapper, driven by
    # the same linear policy on its features through two episode ends, gives the features and
    # the commands the law gives (one feature map for both)
    venv = FlutterVecEnv(2, seed=5, observation=obs, max_episode_steps=30)
    base = load_law(aug.residual, venv) if aug.residual else None
    wrapped = AugmentedVecEnv(venv, aug, {0.9: base} if base is not None else None)
    m = venv.observation_space.shape[0]
    J = np.random.default_rng(2).normal(size=(1, aug.features_dim(m))) * 0.2
    pol = LinearPolicy(J)
    law = (ResidualLaw(pol, aug, base) if aug.residual else HistoryLaw(pol, aug)).for_env(venv)
    f = wrapped.reset()
    raw = wrapped.obs.copy()
    state, starts = None, np.ones(2, dtype=bool)
    for _ in range(70):
        a_law, state = law.predict(raw, state, starts)
        r, _ = pol.predict(f)
        cmd = r if aug.residual is None else np.clip(wrapped.base_action + aug.authority * r, -1, 1)
        np.testing.assert_allclose(np.clip(cmd, -1, 1), a_law, rtol=1e-6, atol=1e-7)
        f, _, done, _ = wrapped.step(r)
        raw, starts = wrapped.obs.copy(), done
    assert wrapped.observation_space.shape == (aug.features_dim(m),)


@pytest.mark.slow
def test_history_and_residual_runs_resume_exactly(tmp_path):
    # Reference: the uninterrupted run (as tests/learners/test_ppo.py): the wrapper's memory is in the
    # checkpoint, so the resumed run's weights agree bit for bit; the folders load as laws
    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY.replace("3072", "2048"))
    for name, kw in (("hist", dict(obs="partial", history=2)), ("res", dict(obs="sensors", residual="lqg-gust"))):
        assert_resume_exact(tmp_path / name, 1024, seed=1, config=cfg, **kw)
        venv = FlutterVecEnv(1, seed=0, observation=kw["obs"])
        law = load_law(f"ppo:{tmp_path / name / 'full'}", venv)
        assert isinstance(law, HistoryLaw if name == "hist" else ResidualLaw)
        wrong = FlutterVecEnv(1, seed=0, observation="full")
        with pytest.raises(FlutterInputError, match="trained for another observation"):
            law.for_env(wrong)


@pytest.mark.parametrize("kw,msg", [
    (dict(history=0), r"history must be an integer >= 1, got 0"),
    (dict(history=17), r"history must be an integer in \[1, 16\], got 17"),
    (dict(residual="lqg-gust", authority=0.0), r"authority .*0"),
    (dict(residual="lqg-gust", authority=1.5), r"authority .*1.5"),
    (dict(residual="mpc"), r"residual must be one of"),
    (dict(residual="lqg-gust", history=2), r"cannot be combined"),
])
def test_bad_augmentation_is_one_line(kw, msg):
    with pytest.raises(FlutterInputError, match=msg):
        Augmentation(**kw)


def test_residual_on_another_observation_or_base_is_refused():
    with pytest.raises(FlutterInputError, match=r"residual 'lqg-gust' reads the 'sensors' observation; obs is "
                                                 r"'partial': pass --obs sensors"):
        TrainConfig(obs="partial", residual="lqg-gust")
    env = FlutterVecEnv(1, seed=0, observation="partial")
    with pytest.raises(FlutterInputError, match=r"trained on base law 'lqg-gust', not 'h2-gust'"):
        ResidualLaw(LinearPolicy(np.zeros((1, 3))), Augmentation(residual="lqg-gust"), load_law("h2-gust", env))


def test_sweep_families_name_their_augmentation():
    # Reference: Augmentation.parse is slug's inverse; a family ALGO:OBS:AUG trains with it
    from benchmarks.studies.sweep import training_jobs
    from benchmarks.studies.sweep_config import SweepConfig, pairs_arg

    for aug in (Augmentation(history=4), Augmentation(residual="lqg-gust"),
                Augmentation(residual="h2-gust", authority=0.1)):
        assert Augmentation.parse(aug.slug) == aug
    cfg = SweepConfig(pairs=pairs_arg("ppo:partial:h4,ppo:sensors:residual-lqg-gust@0.1,sac:partial"), seeds=1)
    families, jobs = training_jobs(cfg, "out")
    assert list(families) == ["ppo-partial-h4", "ppo-sensors-residual-lqg-gust@0.1", "sac-partial"]
    assert [j.options.augmentation.to_data() for j in jobs] == [
        {"history": 4, "residual": None, "authority": 0.25}, {"history": 1, "residual": "lqg-gust", "authority": 0.1},
        None]
    for bad in ("ppo:partial:x3", "ppo:partial:h99", "ppo:sensors:residual-mpc", "ppo:partial:h2:extra"):
        with pytest.raises(FlutterInputError, match="augmentation|expected ALGO:OBS"):
            pairs_arg(bad)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_a_new_residual_run_acts_as_its_base_law(tmp_path, algo):
    # Reference: the base law itself (lqg-gust, same environment): a residual run's policy before
    # any update gives a correction of exactly 0 (its last layer zeroed), so the law is the base
    from agents.controllers.learned import LearnedPolicy
    from agents.learners.run_config import TrainConfig
    from agents.learners.train import _build

    cfg = TrainConfig(algo=algo, obs="sensors", residual="lqg-gust", timesteps=64, n_envs=2).run_config()
    model, vn, _, base = _build(cfg, tmp_path, None)
    pol = LearnedPolicy(model.policy, vn.obs_rms.mean, vn.obs_rms.var, vn.epsilon, vn.clip_obs, cfg)
    env = FlutterVecEnv(2, seed=9, observation="sensors")
    lqg = load_law("lqg-gust", env)
    law = ResidualLaw(pol, Augmentation(residual="lqg-gust"), lqg)
    o = env.reset()
    s_law = s_base = None
    for t in range(20):
        a, s_law = law.predict(o, s_law, np.full(2, t == 0))
        b, s_base = lqg.predict(o, s_base, np.full(2, t == 0))
        np.testing.assert_array_equal(a, b)
        o, *_ = env.step(b)


def test_a_residual_trains_on_the_base_designed_at_each_episodes_mach():
    # Reference: the base law designed at each Mach number alone (as the registry designs it at
    # evaluation): on a twin whose episodes fly at Mach 0.7 or 0.9, every copy's base action is
    # that of the design at its own Mach, through episode ends
    from agents.controllers.registry import make_controller
    from agents.learners.train import base_laws
    from flutter_env.envs.view import law_view

    venv = FlutterVecEnv(6, seed=4, observation="sensors", mach={"choice": [0.7, 0.9]}, max_episode_steps=25)
    aug = Augmentation(residual="lqg-gust")
    bases = base_laws(aug, venv)
    assert sorted(bases) == [0.7, 0.9]
    wrapped = AugmentedVecEnv(venv, aug, bases)
    view = law_view(venv)
    alone = {m: make_controller("lqg-gust", view.wing, m).for_env(view) for m in (0.7, 0.9)}
    states = {m: None for m in alone}
    wrapped.reset()
    starts = np.ones(6, dtype=bool)
    for _ in range(60):
        o, mach = wrapped.obs.copy(), venv.core.per_copy.mach.copy()
        assert set(np.round(mach, 6)) <= {0.7, 0.9}
        for m, law in alone.items():
            a, states[m] = law.predict(o, states[m], starts)
            rows = np.isclose(mach, m)
            np.testing.assert_allclose(wrapped.base_action[rows], np.asarray(a, dtype=np.float64)[rows], atol=1e-7)
        _, _, starts, _ = wrapped.step(np.zeros((6, 1), dtype=np.float32))
