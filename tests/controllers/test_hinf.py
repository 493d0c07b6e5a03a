"""The H∞ law (``hinf-sensors``).

References: python-control's L∞ norm (SLICOT AB13DD) and a frequency sweep of the closed loop
(the design's γ bounds the loop's H∞ norm from above, γ_min from below); central differences
of ``predict`` for the exact linearisation; simulation with the ideal actuator for survival.
"""

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.envs.sb3 import FlutterVecEnv

pytest.importorskip("slycot")


def _env(**kw):
    venv = FlutterVecEnv(1, seed=0, **kw)
    venv.reset()
    return venv


@pytest.fixture(scope="module")
def law(newsom_models):
    from agents.controllers.hinf import design_hinf

    venv = _env(observation="sensors")
    return design_hinf(newsom_models[0.9], 1.5), venv


@pytest.fixture(scope="module")
def bound(law):
    unbound, venv = law
    return unbound.for_env(venv), venv


def _closed_loop(P, b):
    Ak, Bk, Ck, Dk = b.Ak, b.Bk, b.Ck, b.Dk
    A, Bw, Bu, Ce, Deu, Co, Dow = (P[k] for k in ("A", "Bw", "Bu", "Ce", "Deu", "Co", "Dow"))
    Acl = np.block([[A + Bu @ Dk @ Co, Bu @ Ck], [Bk @ Co, Ak]])
    Bcl = np.vstack([Bw + Bu @ Dk @ Dow, Bk @ Dow])
    Ccl = np.hstack([Ce + Deu @ Dk @ Co, Deu @ Ck])
    Dcl = Deu @ Dk @ Dow
    return Acl, Bcl, Ccl, Dcl


def test_closed_loop_hinf_norm_between_gamma_min_and_gamma(bound):
    import control

    b, venv = bound
    Acl, Bcl, Ccl, Dcl = _closed_loop(b.plant(venv), b)
    assert np.abs(np.linalg.eigvals(Acl)).max() < 1.0
    dt = venv.core.dt
    norm, _ = control.linfnorm(control.ss(Acl, Bcl, Ccl, Dcl, dt), tol=1e-8)
    assert b.gamma_min * (1 - 1e-3) <= norm <= b.gamma * (1 + 1e-6)
    # an independent frequency sweep on the unit circle agrees with AB13DD's peak
    w = np.linspace(0.0, np.pi, 4001)
    n = Acl.shape[0]
    peak = max(np.linalg.svd(Ccl @ np.linalg.solve(np.exp(1j * x) * np.eye(n) - Acl, Bcl) + Dcl,
                             compute_uv=False)[0] for x in w)
    assert peak <= norm * (1 + 1e-6)
    assert peak >= 0.9 * norm


def test_linearization_is_exact(bound):
    b, venv = bound
    lin = b.linearize(venv.observation_space.shape[0])
    rng = np.random.default_rng(0)
    x = rng.normal(size=b.n_states) * 1e-6
    o = rng.normal(size=venv.observation_space.shape[0]) * 1e-3
    a, x2 = b.predict(o, state=x)
    assert float(a[0]) == pytest.approx(float(lin.C[0] @ x + lin.D[0] @ o), rel=1e-5, abs=1e-9)
    assert np.allclose(x2, lin.A @ x + lin.B @ o, rtol=1e-10, atol=1e-14)


def test_stable_loop_and_survival_with_the_ideal_actuator(law):
    from agents.certificate import certify
    from flutter_env.evaluation.runs import run_episodes

    unbound, _ = law
    venv = _env(observation="sensors")
    cert = certify(None, venv.core, lin=unbound.for_env(venv).linearize(venv.observation_space.shape[0]))
    assert cert.stable and cert.flutter_mode_damping > 0.1
    r = run_episodes(unbound, {"observation": "sensors", "actuator": "ideal", "sensor_noise": 0.05}, 8, 5.0, 0)
    assert r["survival_rate"] == 1.0


def test_bad_input(law, monkeypatch):
    import sys
    from dataclasses import replace

    unbound, venv = law
    with pytest.raises(FlutterInputError, match="sensors"):
        unbound.for_env(_env(observation="partial"))
    with pytest.raises(FlutterInputError, match="gamma_factor"):
        replace(unbound, gamma_factor=0.5).for_env(venv)
    with pytest.raises(FlutterInputError, match="rho"):
        replace(unbound, rho=-1.0).for_env(venv)
    with pytest.raises(FlutterInputError, match="bound"):
        unbound.predict(np.zeros(venv.observation_space.shape[0]))
    monkeypatch.setitem(sys.modules, "slycot", None)
    with pytest.raises(FlutterInputError, match="pip install slycot"):
        unbound.for_env(venv)
