"""Roger fit and the two state-space realisations."""

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.rfa import fit_roger
from flutter_env.aeroelastic.statespace import StructuralModel, paper_state_space, roger_state_space
from flutter_env.wings import TypicalSection


def _synthetic_tables(beta=0.3, n=2):
    # exactly of Roger's form: the fit must recover the coefficients (analytic reference)
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, n, n + 2))
    k = np.array([0.0, 0.1, 0.2, 0.4, 0.7, 1.0])
    p = 1j * k
    Q = A[0] + A[1] * p[:, None, None] + A[2] * (p**2)[:, None, None] + A[3] * (p / (p + beta))[:, None, None]
    return AeroTables(mach=0.5, k_reduced=k, b_ref=0.3, Q_hh=Q[:, :, :n], Q_hd=Q[:, :, n:n + 1],
                      Q_hg=Q[:, :, n + 1:]), A


def test_fit_recovers_exact_roger_form():
    tb, A = _synthetic_tables()
    fit = fit_roger(tb, [0.3])
    np.testing.assert_allclose(fit.A, A, atol=1e-10)
    assert fit.max_error.max() < 1e-10


def test_fit_reproduces_tables_at_fitted_k(newsom_models):
    # the fit passes through Q(0) exactly and stays within its reported error elsewhere
    m = newsom_models[0.9]
    model = m.fit.evaluate(1j * m.tables.k_reduced)
    data = m.tables.full()
    np.testing.assert_allclose(model[0], data[0].real, atol=1e-12 * np.abs(data).max())
    scale = np.abs(data).max(axis=0)
    assert np.all(np.abs(model - data).max(axis=0) / scale <= m.fit.max_error + 1e-12)
    # the flutter-critical motion block near the flutter frequency is fitted well
    i = int(np.argmin(np.abs(m.tables.k_reduced - m.fit.betas[0])))
    blk = np.abs(model[i, :2, :2] - data[i, :2, :2]) / np.abs(data[:, :2, :2]).max()
    assert blk.max() < 0.1


def test_bad_lags_rejected():
    tb, _ = _synthetic_tables()
    with pytest.raises(FlutterInputError, match="betas"):
        fit_roger(tb, [0.0])


@pytest.mark.parametrize("mach", [0.7, 0.9])
def test_paper_and_roger_realisations_same_eigenvalues_and_response(newsom_models, mach):
    # Reference: the second realisation inside the project; both come from Eq. 9.
    m = newsom_models[mach]
    qbar = 1.5 * m.flutter("rfa").qbar
    a = m.state_space(qbar, "paper")
    b = m.state_space(qbar, "roger")
    ea = np.sort_complex(a.eigenvalues())
    eb = np.sort_complex(b.eigenvalues())
    np.testing.assert_allclose(ea, eb, rtol=1e-7, atol=1e-7)
    # identical transfer from [δ, w_g] to q at a few frequencies
    n = a.n
    for w in (10.0, 70.0, 300.0):
        s = 1j * w
        ga = np.linalg.solve(s * np.eye(a.n_states) - a.A, np.hstack([a.B, a.H]))[:n]
        gb = np.linalg.solve(s * np.eye(b.n_states) - b.A, np.hstack([b.B, b.H]))[:n]
        np.testing.assert_allclose(ga, gb, rtol=1e-7, atol=1e-12 * np.abs(ga).max())


def test_paper_form_has_3n_states_and_python_control_export(newsom_models):
    m = newsom_models[0.9]
    ss = m.state_space(5000.0)
    assert ss.n_states == 15
    sys = ss.to_control()
    assert sys.nstates == 15 and sys.ninputs == 2
    np.testing.assert_allclose(np.sort_complex(sys.poles()), np.sort_complex(ss.eigenvalues()), rtol=1e-9)


def test_state_space_rejects_bad_flow():
    w = TypicalSection()
    st = w.structure()
    fit = fit_roger(w.tables(), [0.3])
    with pytest.raises(FlutterInputError, match="density must be > 0"):
        paper_state_space(st, fit, 2.0, 0.0)
    with pytest.raises(FlutterInputError, match="velocity must be > 0"):
        roger_state_space(st, fit, -1.0, 1.0)
    assert isinstance(st, StructuralModel)
