"""Karpel's minimum-state fit (flutter_env.aeroelastic.minimum_state): an analytic function of its own form
recovered, and the fitted flutter points against the p-k solution of the same tables."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.flutter import flutter_rfa
from flutter_env.aeroelastic.minimum_state import fit_minimum_state, flutter_weights, minimum_state_space
from flutter_env.wings import get_wing


def _ms_tables(betas, n=2, c=4, seed=1):
    """Tables sampled from a minimum-state function with known coefficients."""
    rng = np.random.default_rng(seed)
    m = len(betas)
    A = rng.normal(size=(3, n, c))
    D, E = rng.normal(size=(n, m)), rng.normal(size=(m, c))
    k = np.array([0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5])
    p = 1j * k
    t = p[:, None] / (p[:, None] + np.asarray(betas)[None, :])
    Q = A[0] + A[1] * p[:, None, None] + A[2] * (p**2)[:, None, None] + np.einsum("rj,lj,jc->lrc", D, t, E)
    return AeroTables(mach=0.5, k_reduced=k, b_ref=1.0, Q_hh=Q[:, :, :n], Q_hd=Q[:, :, n:n + 1],
                      Q_hg=Q[:, :, n + 1:]), (A, D, E)


def test_minimum_state_fit_recovers_a_known_function():
    # Reference: an analytic minimum-state function (roots 0.1, 0.4, 1.1; random A0..A2, D, E):
    # with its roots given, the alternating solve reproduces it (1e-8 of its scale) at the
    # tabulated k and between them, and A0..A2 and the product D diag(t) E exactly
    betas = [0.1, 0.4, 1.1]
    tables, (A, D, E) = _ms_tables(betas)
    fit = fit_minimum_state(tables, 3, betas=np.array(betas))
    assert fit.max_error.max() < 1e-8
    np.testing.assert_allclose(fit.A, A, atol=1e-7 * np.abs(A).max())
    p = 1j * np.array([0.07, 0.33, 0.9, 1.4])
    t = p[:, None] / (p[:, None] + np.array(betas)[None, :])
    want = A[0] + A[1] * p[:, None, None] + A[2] * (p**2)[:, None, None] + np.einsum("rj,lj,jc->lrc", D, t, E)
    np.testing.assert_allclose(fit.evaluate(p), want, atol=1e-7 * np.abs(want).max())


def test_minimum_state_roots_searched_fit_the_function():
    # Reference: the same analytic function; with its roots searched from the geometric spread
    # the fit's largest element error is below 1e-3 of each element's scale
    tables, _ = _ms_tables([0.1, 0.4, 1.1])
    assert fit_minimum_state(tables, 3, search_evaluations=400).max_error.max() < 1e-3


def test_two_state_minimum_state_meets_pk_on_the_section():
    # Reference: the p-k solution of the section's Theodorsen tables: two aerodynamic states
    # (the plant's 4 + 2 states) flutter within 1 % in q̄ and ω (measured -0.32 %, -0.11 %)
    m = get_wing("typical-section-flap").model(0.2)
    fit = fit_minimum_state(m.tables, 2, search_evaluations=200)
    pk, fp = m.flutter("pk"), flutter_rfa(m.structure, fit, **m.sweep_kwargs())
    assert fp.qbar == pytest.approx(pk.qbar, rel=0.01) and fp.omega == pytest.approx(pk.omega, rel=0.01)
    ss = minimum_state_space(m.structure, fit, fp.velocity, fp.density)
    assert ss.n_states == 2 * m.n_modes + 2


@pytest.mark.slow
def test_eight_state_minimum_state_meets_pk_on_goland():
    # Reference: the p-k solution of the Goland wing's doublet-lattice tables at Mach 0.45: eight
    # aerodynamic states weighted towards k_F (2 x 6 + 8 = 20 states; Roger needs 4 lags, 36)
    # flutter within 1 % (measured -0.64 % in q̄, -0.38 % in ω)
    m = get_wing("goland-dlm").model(0.45)
    pk = m.flutter("pk")
    fit = fit_minimum_state(m.tables, 8, weights=flutter_weights(m.tables.k_reduced, pk.k_reduced),
                            search_evaluations=600)
    fp = flutter_rfa(m.structure, fit, **m.sweep_kwargs())
    assert fp.qbar == pytest.approx(pk.qbar, rel=0.01) and fp.omega == pytest.approx(pk.omega, rel=0.01)


@pytest.mark.parametrize("bad", [0, 25, 2.5, True])
def test_bad_state_count_is_one_line(bad):
    tables, _ = _ms_tables([0.1, 0.4, 1.1])
    with pytest.raises(FlutterInputError, match=r"n_states must be an integer in \[1, 24\]"):
        fit_minimum_state(tables, bad)


def test_bad_roots_and_weights_are_one_line():
    tables, _ = _ms_tables([0.1, 0.4, 1.1])
    with pytest.raises(FlutterInputError, match="betas must be 3 finite roots > 0"):
        fit_minimum_state(tables, 3, betas=np.array([0.1, -0.4, 1.1]))
    with pytest.raises(FlutterInputError, match="k_flutter must be finite and > 0"):
        flutter_weights(tables.k_reduced, 0.0)


def test_a_wing_chooses_the_minimum_state_fit_and_the_plant_refuses_it():
    # Reference: the p-k solution of the same tables (the wing's rfa choice reaches the fit), and
    # the contract that the environment's plant is a Roger form
    from flutter_env.config import EnvConfig

    m = get_wing("typical-section-flap", rfa="ms-2").model(0.2)
    assert m.fit.betas.size == 2
    assert m.flutter("rfa").qbar == pytest.approx(m.flutter("pk").qbar, rel=0.01)
    with pytest.raises(FlutterInputError, match="the plant and the laws need a Roger fit"):
        m.state_space(m.flutter().qbar)
    with pytest.raises(FlutterInputError, match="the environment's plant needs a Roger fit"):
        EnvConfig(wing="typical-section-flap", rfa="ms-2")
    for bad in ("ms-0", "ms-25", "ms-x"):
        with pytest.raises(FlutterInputError, match=r"or 'ms-M' with M aerodynamic states in \[1, 24\]"):
            get_wing("goland-dlm", rfa=bad)
