"""Rational fits that match the aerodynamic tables: Roger with several lag roots chosen by
optimisation (flutter_env.aeroelastic.rfa.optimal_lags), the wing's ``rfa`` choice, and each task wing's
fitted flutter point against the direct p-k of the same tables."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.flutter import flutter_rfa
from flutter_env.aeroelastic.rfa import _least_squares, default_lags, fit_roger, optimal_lags
from flutter_env.wings import get_wing


def _roger_tables(betas, seed=0) -> tuple[AeroTables, np.ndarray]:
    """Tables sampled from a Roger function with known coefficients (2 modes, 4 columns)."""
    rng = np.random.default_rng(seed)
    k = np.array([0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.2, 1.5])
    A = rng.normal(size=(3 + len(betas), 2, 4))
    p = 1j * k
    Q = A[0] + A[1] * p[:, None, None] + A[2] * (p**2)[:, None, None]
    for j, b in enumerate(betas):
        Q = Q + A[3 + j] * (p / (p + b))[:, None, None]
    return AeroTables(mach=0.5, k_reduced=k, b_ref=1.0, Q_hh=Q[:, :, :2], Q_hd=Q[:, :, 2:3], Q_hg=Q[:, :, 3:4]), A


def test_optimised_lags_recover_a_known_roger_function():
    # Reference: an analytic Roger function with lag roots 0.12 and 0.6 and random
    # coefficients, sampled at 14 k: the optimiser, started from Tiffany & Adams' spread,
    # finds the roots (1e-4 relative) and the fit the coefficients (1e-6)
    tables, A = _roger_tables([0.12, 0.6])
    betas = optimal_lags(tables, 2)
    np.testing.assert_allclose(betas, [0.12, 0.6], rtol=1e-4)
    fit = fit_roger(tables, betas)
    np.testing.assert_allclose(fit.A, A, atol=1e-6 * np.abs(A).max() + 1e-6)
    assert fit.max_error.max() < 1e-6


def test_optimised_lags_never_fit_worse_than_their_start():
    # Reference: the starting point itself (the spread roots): on the paper wing's Mach 0.9
    # tables the optimised three-lag fit's element-scaled residual is below the spread's
    w = get_wing("newsom")
    tb = w.model(0.9).tables
    wt = w.fit_weights(tb.k_reduced)
    data = tb.full()
    scale = np.max(np.abs(data), axis=0).reshape(-1)
    scale = np.maximum(scale, 1e-3 * scale.max())
    k = np.asarray(tb.k_reduced)

    def cost(b):
        return _least_squares(k, data, np.asarray(b), True, wt, scale)[1]

    b = optimal_lags(tb, 3, wt)
    assert np.all(np.diff(b) > 0) and cost(b) < cost(default_lags(3, float(k.max())))


@pytest.mark.parametrize("wing,mach,rfa", [("goland-dlm", 0.45, "roger-4"), ("typical-section-flap", 0.2, "roger-2"),
                                           ("newsom", 0.9, "roger-2"), ("newsom", 0.7, "roger-2")])
def test_each_task_wing_has_a_fit_that_flutters_with_its_tables(wing, mach, rfa):
    # Reference: the direct p-k solution of the same doublet-lattice (or Theodorsen) tables,
    # which needs no rational fit: the fitted state space's flutter q̄ and ω within 1 %
    m = get_wing(wing, rfa=rfa).model(mach)
    pk, fit = m.flutter("pk"), m.flutter("rfa")
    assert m.fit.n_lags == int(rfa.split("-")[1])
    assert fit.qbar == pytest.approx(pk.qbar, rel=0.01)
    assert fit.omega == pytest.approx(pk.omega, rel=0.01)


def test_two_optimised_lags_meet_exact_theodorsen_on_the_section():
    # Reference: Hodges & Pierce problem 5.5, exact Theodorsen: U_F/(b ω_α) = 2.1839,
    # ω_F/ω_α = 0.6490; one lag at k_F misses by -2.0 % and -5.4 % (measured), two optimised
    # lags meet both within 0.5 %
    w = get_wing("typical-section", rfa="roger-2")
    ix = w.flutter_indices(w.model().flutter())
    assert ix["speed_index"] == pytest.approx(2.1839, rel=0.005)
    assert ix["frequency_ratio"] == pytest.approx(0.6490, rel=0.005)
    one = get_wing("typical-section", rfa="roger-1")
    assert one.model().fit.n_lags == 1


def test_the_paper_wing_keeps_its_one_lag_fit():
    # Reference: the paper's Eq. 7 with one lag at k_F (the reproduction figures rest on it):
    # the default wing's fit is unchanged by the rfa choice's default
    m = get_wing("newsom").model(0.9)
    assert m.fit.n_lags == 1
    assert flutter_rfa(m.structure, m.fit, **m.sweep_kwargs()).qbar == pytest.approx(m.flutter("rfa").qbar)


@pytest.mark.parametrize("bad", ["roger-0", "roger-9", "pade-2", "roger-x"])
def test_bad_rfa_is_one_line(bad):
    with pytest.raises(FlutterInputError, match=r"rfa must be 'roger-N' with N lags in \[1, 8\]"):
        get_wing("goland-dlm", rfa=bad)
