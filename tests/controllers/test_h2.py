"""The H2 laws on the gust-augmented plant (``lqg-gust``, ``h2-gust``) and ``mpc-gust``.

References: the separation principle (the loop's eigenvalues are the regulator's A + B K and
the estimator error's (I - M C) Φ); the full-information cost tr(P W) of the Riccati solution
equals the stationary cost from the discrete Lyapunov equation of the closed loop (a second
method), and bounds the estimator law's cost, which approaches it as the sensor noise falls;
the Q = 0 property (the cost sees no wing state: every stable open-loop root stays, every
unstable one moves to its mirror 1/z̄); with no constraint active the MPC's first move is the
law it tracks.
"""

import numpy as np
import pytest
import scipy.linalg

from agents.certificate import closed_loop
from agents.controllers.h2 import design_h2, h2_gains
from agents.controllers.mpc import design_mpc
from flutter_env._validate import FlutterInputError
from flutter_env.envs.dynamics import loop_matrix
from flutter_env.envs.sb3 import FlutterVecEnv


def _venv(**kw):
    venv = FlutterVecEnv(1, seed=0, **kw)
    venv.reset()
    return venv


@pytest.fixture(scope="module")
def m9(newsom_models):
    return newsom_models[0.9]


def _stationary_cost(M, W_full, nz, rho, dt):
    """E[δ²] + ρ E[δ̇²] of x' = M x + noise (covariance W_full), δ at nz, δ_prev at nz + 1."""
    S = scipy.linalg.solve_discrete_lyapunov(M, W_full)
    vd = S[nz, nz]
    vr = (S[nz, nz] - 2 * S[nz, nz + 1] + S[nz + 1, nz + 1]) / dt**2
    return vd + rho * vr, vd


@pytest.mark.parametrize("observation,actuator", [("sensors", "limited"), ("sensors", "ideal"),
                                                  ("partial", "limited")])
def test_separation_principle(m9, observation, actuator):
    venv = _venv(observation=observation, actuator=actuator)
    core = venv.core
    b = design_h2(m9, 1.5, observation).for_env(venv)
    g = h2_gains(b.Phi, b.Gamma, b.Gamma_r, core.actuator, b.rate_weight)
    M = closed_loop(core, core.cond[0], b.linearize(core.obs_dim), with_gust=True)
    mu = list(np.linalg.eigvals(M))
    expected = np.concatenate([g.closed_loop_eigenvalues, b.estimator_eigenvalues()])
    for e in expected:
        j = int(np.argmin(np.abs(np.array(mu) - e)))
        assert abs(mu[j] - e) < 1e-7, (e, mu[j])
        mu.pop(j)
    assert np.allclose(mu, 0.0, atol=1e-7)  # δ_prev of the loop and of the controller
    assert np.abs(expected).max() < 1.0


def test_q0_mirror_property_on_the_flutter_root():
    venv = _venv(observation="sensors")
    core, c = venv.core, venv.core.cond[0]
    ol = np.linalg.eigvals(c.Phi)
    cl = h2_gains(c.Phi, c.Gamma, c.Gamma_r, core.actuator, 1e-4).closed_loop_eigenvalues
    unstable = ol[np.abs(ol) > 1]
    assert unstable.size == 2  # the flutter pair at 1.5 q̄_F
    for z in ol:
        target = 1 / np.conj(z) if abs(z) > 1 else z
        assert np.abs(cl - target).min() < 1e-9 * max(1.0, abs(target))


def test_full_information_cost_is_the_riccati_trace_and_bounds_the_estimator_law(m9):
    venv = _venv(observation="sensors")
    core, c = venv.core, venv.core.cond[0]
    nz, rho, dt = c.Phi.shape[0], 1e-4, core.dt
    g = h2_gains(c.Phi, c.Gamma, c.Gamma_r, core.actuator, rho)
    W = c.L @ c.L.T
    M = loop_matrix(c, core.actuator, g.K[:nz], float(g.K[nz]), 0.0, nz)
    Wf = np.zeros_like(M)
    Wf[:nz, :nz] = W
    j_fi, _ = _stationary_cost(M, Wf, nz, rho, dt)
    assert j_fi == pytest.approx(g.cost(W), rel=1e-6)
    costs = []
    for sigma in (0.05, 0.005, 0.0005):
        b = design_h2(m9, 1.5, "sensors", rate_weight=rho)
        b = type(b)(**{**b.__dict__, "design_noise": sigma, "sigma_floor": sigma}).for_env(venv)
        lin = b.linearize(core.obs_dim)
        ML = closed_loop(core, c, lin, with_gust=True)
        # sensor noise n (σ I on the accelerometers) enters the controller through B_c, the command through D_c
        ns = b.n_sensors
        Gn = np.zeros((ML.shape[0], ns))
        S_d, S_u, R_d, R_u, A_d, A_u = core.actuator.small_signal()
        du = core.command_scale * lin.D[0, :ns]
        Gn[:nz] = np.outer(c.Gamma * S_u + c.Gamma_r * R_u, du)
        Gn[nz] = A_u * du
        Gn[nz + 2:] = lin.B[:, :ns]
        Wl = np.zeros_like(ML)
        Wl[:nz, :nz] = W
        Wl += sigma**2 * Gn @ Gn.T
        costs.append(_stationary_cost(ML, Wl, nz, rho, dt)[0])
    assert j_fi <= costs[2] <= costs[1] <= costs[0]
    assert costs[2] - j_fi < 0.5 * (costs[0] - j_fi)


def test_lqg_gust_survives_and_beats_lqg_sensors_on_rms(m9):
    from agents.controllers.observer import design_lqg
    from flutter_env.evaluation.runs import run_episodes

    kw = {"observation": "sensors", "sensor_noise": 0.05}
    h2 = run_episodes(design_h2(m9, 1.5, "sensors"), kw, 8, 5.0, 20_000)
    lqg = run_episodes(design_lqg(m9, 1.5), kw, 8, 5.0, 20_000)
    assert h2["survival_rate"] == 1.0
    assert h2["td_rms_delta_deg_per_mps"] < lqg["td_rms_delta_deg_per_mps"]


def test_mpc_gust_unconstrained_is_the_law_it_tracks(m9):
    venv = _venv(observation="sensors")
    core = venv.core
    mpc = design_mpc(m9, 1.5, gust=True).for_env(venv)
    law = design_h2(m9, 1.5, "sensors").for_env(venv)
    a = mpc.linearize(core.obs_dim)
    b = law.linearize(core.obs_dim)
    for x, y in ((a.A, b.A), (a.B, b.B), (a.C, b.C), (a.D, b.D)):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12 * np.abs(y).max())
    rng = np.random.default_rng(0)
    small = rng.normal(size=(1, core.obs_dim)) * 1e-3
    ua, _ = mpc.predict(small)
    ub, _ = law.predict(small)
    np.testing.assert_allclose(ua, ub, rtol=1e-6, atol=1e-9)


def test_bad_input_is_refused(m9):
    with pytest.raises(FlutterInputError, match="rate_weight"):
        design_h2(m9, 1.5, "sensors", rate_weight=-1.0)
    with pytest.raises(FlutterInputError, match="observation"):
        design_h2(m9, 1.5, "full")
    with pytest.raises(FlutterInputError, match="'partial'"):
        design_h2(m9, 1.5, "partial").for_env(_venv(observation="sensors"))
