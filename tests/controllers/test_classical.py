"""The observer-based and predictive laws: LQG (Kalman filter + LQR gains) and linear MPC.

References: the separation principle (the LQG loop's eigenvalues are those of the state
feedback Φ + Γ K and of the estimator error (I - M C) Φ); the innovation of a steady-state
Kalman filter is white; with no constraint active the MPC's QP optimum is the unconstrained
law it is built on; a brute-force constrained minimiser (SLSQP) for the constrained QP.
"""

import math

import numpy as np
import pytest

from agents.certificate import closed_loop
from agents.controllers.mpc import MPCLaw, design_mpc
from agents.controllers.observer import design_lqg
from flutter_env._validate import FlutterInputError
from flutter_env.envs.sb3 import FlutterVecEnv


@pytest.fixture(scope="module")
def m9(newsom_models):
    return newsom_models[0.9]


@pytest.fixture(scope="module")
def lqg(m9):
    return design_lqg(m9, 1.5)


def _env(n=1, **kw):
    venv = FlutterVecEnv(n, seed=0, **kw)
    venv.reset()
    return venv


@pytest.mark.parametrize("actuator", ["ideal", "limited"])
def test_lqg_separation_principle(lqg, actuator):
    venv = _env(observation="sensors", actuator=actuator)
    b = lqg.for_env(venv)
    core = venv.core
    cond = core.cond[0]
    M = closed_loop(core, cond, b.linearize(core.obs_dim), with_gust=True)
    mu = list(np.linalg.eigvals(M))
    if actuator == "ideal":
        sf = np.linalg.eigvals(cond.Phi + np.outer(cond.Gamma, b.K))
    else:  # the deflection is a state: z' = Φ z + (Γ - Γ_r) δ + Γ_r δ', δ' = K ẑ
        nz = cond.Phi.shape[0]
        A = np.zeros((nz + 1, nz + 1))
        A[:nz, :nz] = cond.Phi + np.outer(cond.Gamma_r, b.K)
        A[:nz, nz] = cond.Gamma - cond.Gamma_r
        A[nz, :nz] = b.K
        sf = np.linalg.eigvals(A)
    expected = np.concatenate([sf, b.estimator_eigenvalues()])
    for e in expected:
        j = int(np.argmin(np.abs(np.array(mu) - e)))
        assert abs(mu[j] - e) < 1e-8
        mu.pop(j)
    assert np.allclose(mu, 0.0, atol=1e-8)  # the δ / δ_prev bookkeeping states
    assert np.abs(expected).max() < 1.0


def test_lqg_innovation_is_white(lqg):
    # a long simulation with the law in the loop, ideal actuator and sensor noise: the
    # normalised innovation's autocorrelation at lags 1..20 lies inside the 95 % band ±1.96/√T
    venv = FlutterVecEnv(1, seed=5, observation="sensors", actuator="ideal", sensor_noise=0.05,
                         max_episode_steps=10**6)
    obs = venv.reset()
    b = lqg.for_env(venv)
    st = None
    innov = []
    T = 20000
    for _ in range(T):
        nz = b.Phi.shape[0]
        if st is not None:
            zhat = st[0, :nz]
            zpri = b.Phi @ zhat + b.Gamma * obs[0, b.n_sensors]
            innov.append(obs[0, :b.n_sensors] - b.C @ zpri)
        a, st = b.predict(obs, st, None)
        obs, _, done, _ = venv.step(a)
        assert not done.any()
    e = np.array(innov)[1000:]
    S = b.C @ b.P @ b.C.T + b.sensor_noise**2 * np.eye(b.n_sensors)
    w = e @ np.linalg.inv(np.linalg.cholesky(S)).T
    x = w[:, 0] - w[:, 0].mean()
    n = x.size
    ac = np.array([np.dot(x[:-k], x[k:]) / np.dot(x, x) for k in range(1, 21)])
    band = 1.96 / math.sqrt(n)
    assert np.mean(np.abs(ac) < band) >= 0.85, ac  # 95 % band: allow a few of 20 lags outside
    assert abs(np.var(w[:, 0]) - 1.0) < 0.15  # and its variance is the filter's prediction


def test_lqg_survives_with_ideal_actuator_and_realistic_noise(lqg):
    from flutter_env.config import REALISTIC_SENSOR_NOISE
    from flutter_env.evaluation.runs import run_episodes

    r = run_episodes(lqg, {"observation": "sensors", "actuator": "ideal", "sensor_noise": REALISTIC_SENSOR_NOISE},
                     8, 5.0, 0)
    assert r["survival_rate"] == 1.0


def test_lqg_refuses_other_observations(lqg):
    with pytest.raises(FlutterInputError, match="sensors"):
        lqg.for_env(_env(observation="partial"))


@pytest.fixture(scope="module", params=["track", "lqr"])
def mpc(m9, request):
    venv = _env(observation="full")
    return design_mpc(m9, 1.5, objective=request.param).for_env(venv), venv


def test_mpc_unconstrained_equals_its_law(mpc):
    # 'track': the lqr-partial law; 'lqr': the infinite-horizon discrete LQR of its cost
    # (the finite horizon with the Riccati terminal cost), both to 1e-8
    b, venv = mpc
    xi = np.random.default_rng(2).normal(size=b.n_plant + 1) * 1e-5
    assert abs(float(b.K @ xi)) > 1e-7
    plan, ok = b.solve(xi)
    assert ok
    assert plan[0] == pytest.approx(float(b.K @ xi), rel=1e-8, abs=1e-15)
    # and OSQP, given the same unconstrained problem, agrees to its tolerance
    s, lo, hi = b._solver()
    q = (b.F @ xi) * b.position_limit / b._scale
    s.update(q=q, l=lo * 10, u=hi * 10)
    res = s.solve()
    assert res.x[0] * b.position_limit == pytest.approx(plan[0], rel=1e-3)


def test_mpc_constrained_plan_inside_limits_and_optimal(mpc):
    from scipy.optimize import minimize

    b, venv = mpc
    rng = np.random.default_rng(0)
    for _ in range(3):
        xi = np.concatenate([venv.core.z[0, :b.n_plant] * rng.normal(size=b.n_plant) * 20, [0.1]])
        plan, ok = b.solve(xi)
        assert ok
        assert np.all(np.abs(plan) <= b.position_limit * (1 + 1e-9))
        steps = np.diff(np.concatenate([[xi[-1]], plan]))
        assert np.all(np.abs(steps) <= b.rate_step * (1 + 1e-4))

        def f(v, xi=xi):
            return 0.5 * v @ b.H @ v + (b.F @ xi) @ v

        cons = [{"type": "ineq",
                 "fun": lambda v, i=i, d0=xi[-1]: b.rate_step - abs(np.diff(np.concatenate([[d0], v]))[i])}
                for i in range(b.horizon)]
        ref = minimize(f, np.clip(plan, -b.position_limit, b.position_limit),
                       bounds=[(-b.position_limit, b.position_limit)] * b.horizon, constraints=cons, method="SLSQP",
                       options={"ftol": 1e-14, "maxiter": 1000})
        assert f(plan) <= f(ref.x) + 1e-6 * abs(f(ref.x))


def test_mpc_commands_stay_inside_limits_in_saturating_gust(m9):
    # a 3 m/s gust saturates the surface: every command is inside the limits (no clip needed)
    law = design_mpc(m9, 1.5, horizon=8)
    venv = FlutterVecEnv(2, seed=1, observation="full", gust_intensity=3.0)
    obs = venv.reset()
    b = law.for_env(venv)
    st = None
    prev = venv.core.delta.copy()
    for _ in range(300):
        a, st = b.predict(obs, st, None)
        assert np.all(np.abs(a) <= 1.0)
        cmd = a[:, 0] * b.position_limit
        assert np.all(np.abs(cmd - prev) <= b.rate_step * (1 + 1e-4) + 1e-9)
        obs, _, done, _ = venv.step(a)
        prev = venv.core.delta.copy()
        if done.any():
            break
    s = b.summary()
    assert s["qp_solves"] > 0 and s["fallbacks"] == 0


def test_mpc_solver_failure_falls_back_and_is_counted(mpc, monkeypatch):
    _, venv = mpc
    law = design_mpc(venv.core.model(0.9), 1.5, horizon=4).for_env(venv)
    monkeypatch.setattr(MPCLaw, "solve", lambda self, xi0, solver=None: (None, False))
    obs = venv.core.observe()
    a, _ = law.predict(obs, None, None)
    assert np.all(np.abs(a) <= 1.0) and law.stats["fallbacks"] == 1


@pytest.mark.parametrize("kw,match", [({"horizon": 0}, "horizon"), ({"horizon": 2.5}, "horizon"),
                                      ({"objective": "fast"}, "objective")])
def test_mpc_bad_horizon(m9, kw, match):
    with pytest.raises(FlutterInputError, match=match):
        design_mpc(m9, 1.5, **kw)


def test_sensor_noise_bad_value_and_common_gusts():
    from flutter_env.envs import FlutterSuppressionEnv

    with pytest.raises(FlutterInputError, match="sensor_noise"):
        FlutterSuppressionEnv(observation="sensors", sensor_noise=-0.1)
    # the gust records are the same with and without sensor noise (common random numbers)
    a = FlutterSuppressionEnv(observation="sensors", sensor_noise=0.05, qbar_ratio=0.5)
    b = FlutterSuppressionEnv(observation="sensors", qbar_ratio=0.5)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    d = [oa - ob]
    for _ in range(2000):
        oa, *_ = a.step(np.zeros(1, dtype=np.float32))
        ob, *_ = b.step(np.zeros(1, dtype=np.float32))
        d.append(oa - ob)
    d = np.array(d)
    assert np.all(d[:, -2:] == 0)
    assert np.std(d[:, :4]) == pytest.approx(0.05, rel=0.05)
