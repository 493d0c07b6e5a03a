"""Unsteady aerodynamics: Theodorsen, strip theory and the doublet lattice."""

import math

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aero.dlm import lift_coefficient, panel_aic
from flutter_env.aero.theodorsen import flap_coefficients, section_coefficients, theodorsen
from flutter_env.aeroelastic.geometry import ControlSurface, MeshSpec, Planform, build_mesh


def test_theodorsen_against_jones_approximation():
    # Reference: R. T. Jones's approximation differs from C(k) by at
    # most 0.0145 for k <= 2 (at k ≈ 0.41).
    k = np.linspace(0.01, 2.0, 400)
    jones = 1 - 0.165 * 1j * k / (1j * k + 0.0455) - 0.335 * 1j * k / (1j * k + 0.3)
    err = np.abs(theodorsen(k) - jones)
    assert err.max() == pytest.approx(0.0145, abs=0.0015)
    assert 0.3 < k[np.argmax(err)] < 0.55


def test_steady_section_coefficients_thin_aerofoil():
    # Reference: thin-aerofoil theory, C_Lα = 2π, C_Lδ = 2(π - θ_h + sin θ_h) with
    # cos θ_h = -c, moment about the quarter chord zero for α.
    c = 0.6
    coef = section_coefficients(np.array([0.0]), a=-0.5, c=c)[0]
    assert coef[0, 1] / 2 == pytest.approx(2 * math.pi)
    th = math.acos(-c)
    assert coef[0, 2] / 2 == pytest.approx(2 * (math.pi - th + math.sin(th)))
    assert coef[1, 1] == pytest.approx(0.0, abs=1e-12)
    assert flap_coefficients(-1.0)["T10"] == pytest.approx(math.pi)


@pytest.mark.parametrize("ar,tol", [(6.0, 0.07), (12.0, 0.05)])
def test_dlm_steady_lift_slope_rectangular_wing(ar, tol):
    # References: Helmbold's formula C_Lα = 2π A / (2 + sqrt(A² + 4)); vortex-lattice
    # solutions of rectangular wings lie a few per cent below it (AR 6: 4.2-4.3 per rad).
    pf = Planform(ar / 2, 1.0, 1.0, 0.0)
    mesh = build_mesh(pf, MeshSpec(int(3 * ar), 6, 1), None)
    aic = panel_aic(mesh, 0.0, [0.0, 0.1], 0.5)
    cl = lift_coefficient(mesh, aic, np.ones(mesh.n))[0].real
    helm = 2 * math.pi * ar / (2 + math.sqrt(ar**2 + 4))
    assert cl == pytest.approx(helm, rel=tol)
    assert cl < helm


def test_dlm_small_k_continuity():
    # Reference: k -> 0 limit of the doublet lattice is the vortex lattice (panelaero's documentation).
    pf = Planform(2.0, 0.6, 0.3, math.radians(30))
    mesh = build_mesh(pf, MeshSpec(8, 4, 1), ControlSurface())
    aic = panel_aic(mesh, 0.8, [0.0, 1e-4, 1e-3], 0.2)
    np.testing.assert_allclose(aic[1], aic[0], rtol=0, atol=2e-3 * np.abs(aic[0]).max())
    d1 = np.abs(aic[1] - aic[0]).max()
    d2 = np.abs(aic[2] - aic[0]).max()
    assert d2 > d1  # the change grows with k: smooth, not a jump


def test_symmetric_reduction_equals_full_span_solution():
    # Reference: an independently ordered full-span mesh (left tip to right tip, one mesh)
    # solved by panelaero for a symmetric normalwash.
    from flutter_env.aero.dlm import _import_dlm

    pf = Planform(1.5, 0.5, 0.3, math.radians(20))
    mesh = build_mesh(pf, MeshSpec(6, 4, 1), None)
    k = [0.0, 0.5]
    qsym = panel_aic(mesh, 0.7, k, 0.2)
    # full span built as one strip list from -s to s
    n = mesh.n
    order = np.lexsort((mesh.j[:, 0], mesh.j[:, 1]))
    right = {key: getattr(mesh, key)[order] for key in ("j", "l", "k", "p1", "p3")}
    area, chord = mesh.area[order], mesh.chord[order]

    def mir(p):
        q = p.copy()
        q[:, 1] *= -1
        return q

    grid = {"offset_j": np.vstack([mir(right["j"]), right["j"]]), "offset_l": np.vstack([mir(right["l"]), right["l"]]),
            "offset_k": np.vstack([mir(right["k"]), right["k"]]),
            "offset_P1": np.vstack([mir(right["p3"]), right["p1"]]),
            "offset_P3": np.vstack([mir(right["p1"]), right["p3"]]),
            "N": np.tile([0, 0, 1.0], (2 * n, 1)), "A": np.concatenate([area, area]),
            "l": np.concatenate([chord, chord]), "n": 2 * n}
    DLM = _import_dlm()
    with np.errstate(all="ignore"):
        qfull = DLM.calc_Qjjs(grid, Ma=[0.7], k=[kk / 0.2 for kk in k])[0]
    rng = np.random.default_rng(1)
    w = rng.normal(size=n) + 1j * rng.normal(size=n)
    for i in range(2):
        dcp_full = qfull[i] @ np.concatenate([w, w])
        dcp_half = qsym[i][np.ix_(order, order)] @ w
        np.testing.assert_allclose(dcp_full[n:], dcp_half, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(dcp_full[:n], dcp_half, rtol=1e-10, atol=1e-12)


def test_dlm_rejects_supersonic_mach():
    pf = Planform(1.0, 0.5, 0.5, 0.0)
    mesh = build_mesh(pf, MeshSpec(2, 2, 1), None)
    with pytest.raises(FlutterInputError, match=r"mach must lie in \[0, 1\)"):
        panel_aic(mesh, 1.0, [0.0, 0.1], 0.25)


def test_k_table_needs_zero():
    pf = Planform(1.0, 0.5, 0.5, 0.0)
    mesh = build_mesh(pf, MeshSpec(2, 2, 1), None)
    with pytest.raises(FlutterInputError, match="k = 0"):
        panel_aic(mesh, 0.5, [0.1, 0.2], 0.25)


def test_high_panel_aspect_ratio_warns():
    with pytest.warns(UserWarning, match="aspect ratio"):
        build_mesh(Planform(4.0, 1.0, 1.0, 0.0), MeshSpec(2, 8, 1), None)


def test_strip_rigid_pitch_lift_equals_two_pi():
    # Reference: strip theory's steady lift of a rigid wing at incidence α is 2π α q̄ S
    # (each strip carries the two-dimensional lift-curve slope).
    from flutter_env.aero.strip import strip_tables
    from flutter_env.aeroelastic.structure import modes_from_arrays

    pf = Planform(3.0, 1.0, 0.5, 0.0)
    pts = np.array([[x, y] for x in np.linspace(0, 1, 6) for y in np.linspace(0, 3, 6)])
    heave = np.ones((1, pts.shape[0]))  # rigid heave z = 1 picks out the total lift
    pitch = -(pts[:, 0] - 0.5)[None]  # rigid pitch about x = 0.5, α = 1
    md = modes_from_arrays([1.0, 2.0], [1.0, 1.0], pts, np.vstack([heave, pitch]))
    tb = strip_tables(pf, md, 0.0, [0.0, 0.1], 0.5, None, n_strips=20)
    assert tb.Q_hh[0, 0, 1].real == pytest.approx(2 * np.pi * pf.area, rel=1e-6)
