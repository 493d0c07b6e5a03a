"""The environment's plant on a fit with several lags: the paper's layout [q, q̇, q̈] with the
remaining lag states after it (flutter_env.aeroelastic.statespace.lag_state_space), the -v1 tasks built on
it, and the laws designed on it."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.statespace import lag_state_space, paper_state_space, roger_state_space
from flutter_env.config import EnvConfig
from flutter_env.envs.vector import FlutterVectorEnv
from flutter_env.tasks import TASKS, task_wing
from flutter_env.wings import get_wing


def _transfer(ss, w):
    s = 1j * w
    return np.linalg.solve(s * np.eye(ss.n_states) - ss.A, np.hstack([ss.B, ss.H]))[:ss.n]


def test_one_lag_layout_is_the_papers_equation_12():
    # Reference: the paper's own realisation (Eqs. 10-12, paper_state_space), built from F0..F3
    m = get_wing("newsom").model(0.9)
    U, rho = m.flow_at(1.5 * m.flutter().qbar)
    a, b = paper_state_space(m.structure, m.fit, U, rho), lag_state_space(m.structure, m.fit, U, rho)
    for x, y in ((a.A, b.A), (a.B, b.B), (a.H, b.H)):
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-12 * np.abs(x).max())


@pytest.mark.parametrize("input_lag", [0, 3])
def test_lag_layout_is_the_roger_realisation_in_other_states(input_lag):
    # Reference: the standard Roger augmented-state realisation of the same four-lag fit (a
    # second method): the same eigenvalues and the same transfer from [δ, w_g] to q
    m = get_wing("goland-dlm", rfa="roger-4").model(0.45)
    U, rho = m.flow_at(1.3 * m.flutter().qbar)
    a = lag_state_space(m.structure, m.fit, U, rho, input_lag=input_lag)
    r = roger_state_space(m.structure, m.fit, U, rho, input_lag=input_lag)
    assert a.n_states == r.n_states == 6 * m.n_modes
    np.testing.assert_allclose(np.sort_complex(a.eigenvalues()), np.sort_complex(r.eigenvalues()), rtol=1e-8)
    for w in (5.0, 66.8, 400.0):
        ga, gr = _transfer(a, w), _transfer(r, w)
        np.testing.assert_allclose(ga, gr, rtol=1e-7, atol=1e-9 * np.abs(gr).max())
    # the third block is q̈: the rate of the second (q̇) block
    np.testing.assert_allclose(a.A[m.n_modes:2 * m.n_modes], np.eye(a.n_states)[2 * m.n_modes:3 * m.n_modes],
                               atol=1e-12)


def test_the_inputs_go_through_the_lag_nearest_flutter():
    # Reference: the paper's input model, the steady forces through β = k_F: the lag nearest k_F
    m = get_wing("goland-dlm", rfa="roger-4").model(0.45)
    j = m.input_lag
    assert j == int(np.argmin(np.abs(np.log(m.fit.betas / m.flutter().k_reduced))))
    assert get_wing("newsom").model(0.9).input_lag == 0


def test_bad_input_lag_is_one_line():
    m = get_wing("goland-dlm", rfa="roger-4").model(0.45)
    U, rho = m.flow_at(m.flutter().qbar)
    with pytest.raises(FlutterInputError, match=r"input_lag must be an integer in \[0, 3\], got 4"):
        roger_state_space(m.structure, m.fit, U, rho, input_lag=4)


def test_v1_tasks_flutter_with_their_tables():
    # Reference: the p-k solution of the same tables (no rational fit): each -v1 plant's flutter
    # q̄ and frequency within 1 %; the -v0 tasks keep the paper's one lag
    for tid, t in TASKS.items():
        if tid.endswith("-v1"):
            m = task_wing(tid).model(0.45 if "Goland" in tid else (0.2 if "Section" in tid else 0.9))
            pk, fit = m.flutter("pk"), m.flutter("rfa")
            assert fit.qbar == pytest.approx(pk.qbar, rel=0.01) and fit.omega == pytest.approx(pk.omega, rel=0.01)
            assert t.version == 1 and TASKS[tid.replace("-v1", "-v0")].version == 0
            assert "rfa" not in TASKS[tid.replace("-v1", "-v0")].kwargs


@pytest.mark.parametrize("observation,dim", [("full", 6 * 6 + 2), ("partial", 2 * 6 + 2), ("sensors", 4 + 2)])
def test_the_environment_carries_the_lag_states(observation, dim):
    # Reference: the exact solution of the continuous lag-layout plant (scipy's expm): with no
    # gust and δ = 0 one environment step advances the plant state by expm(A dt); the partial
    # observation is its q̇, q̈ and the full one the whole state
    from scipy.linalg import expm

    env = FlutterVectorEnv(2, wing="goland-dlm", rfa="roger-4", mach=0.45, qbar_ratio=1.3, limits=(2.0, 200.0),
                           observation=observation, gust="none", initial_tip=0.01)
    obs, _ = env.reset(seed=3)
    core = env.core
    assert core.n_plant == 36 and obs.shape == (2, dim)
    n, N = core.n_modes, core.n_plant
    z0 = core.z[:, :N].copy()
    obs, *_ = env.step(np.zeros((2, 1), dtype=np.float32))
    m = task_wing("FlutterGoland-v1").model(0.45)
    A = m.state_space(1.3 * m.flutter().qbar).A
    want = z0 @ expm(A * core.dt).T
    np.testing.assert_allclose(core.z[:, :N], want, rtol=1e-6, atol=1e-9 * np.abs(want).max())
    if observation != "sensors":
        part = want if observation == "full" else want[:, n:3 * n]
        np.testing.assert_allclose(obs[:, :-2], part, rtol=1e-5, atol=1e-6 * np.abs(part).max())


def test_rfa_argument_is_checked():
    with pytest.raises(FlutterInputError, match="rfa must be 'roger-N'"):
        EnvConfig(wing="goland-dlm", rfa="pade-2")
    with pytest.raises(FlutterInputError, match="rfa must be '' \\(the wing's own fit\\) or 'roger-N', got 3"):
        EnvConfig(rfa=3)
    assert EnvConfig(wing="goland-dlm", rfa="roger-4").to_json()["rfa"] == "roger-4"


def test_partial_state_law_reads_only_rates_on_the_lag_plant():
    # Reference: the paper's partial-state law feeds back q̇ and q̈ alone; on the lag plant the
    # lag states' gains are zeroed with the displacements'
    from agents.controllers.linear import design_law

    m = get_wing("goland-dlm", rfa="roger-4").model(0.45)
    law = design_law("lqr-partial", m, 1.3)
    n = m.n_modes
    assert law.n_states == 6 * n and set(law.reads) <= set(range(n, 3 * n)) and law.observation == "partial"
    assert design_law("lqr-full", m, 1.3).observation == "full"
