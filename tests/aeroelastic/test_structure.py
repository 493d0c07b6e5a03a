"""Beam finite elements against analytic results and the Goland wing's published modes."""

import math

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.structure import beam_modes, modes_from_arrays, uniform_beam
from flutter_env.wings import GOLAND


def test_uniform_cantilever_bending_and_torsion_analytic():
    # Reference: Euler-Bernoulli cantilever (β L)^2 = 3.5160, 22.0345; uncoupled torsion
    # ω = (2j - 1) π/2 sqrt(GJ / (I L^2)) (e.g. Hodges & Pierce ch. 3).
    L, EI, GJ, m, Ia = 2.0, 1.0e4, 2.0e3, 5.0, 0.05
    md = beam_modes(uniform_beam(L, 40, EI=EI, GJ=GJ, m=m, I_alpha=Ia, e_cg=0.0), 4)
    bend = sorted(w for w, lab in zip(md.omega, md.labels) if lab.startswith("bending"))
    tors = sorted(w for w, lab in zip(md.omega, md.labels) if lab.startswith("torsion"))
    assert bend[0] == pytest.approx(3.5160 * math.sqrt(EI / (m * L**4)), rel=1e-4)
    assert bend[1] == pytest.approx(22.0345 * math.sqrt(EI / (m * L**4)), rel=1e-3)
    assert tors[0] == pytest.approx(math.pi / 2 * math.sqrt(GJ / (Ia * L**2)), rel=2e-3)


def test_goland_natural_frequencies_within_1_percent():
    # Reference: Goland (1945) / Goland & Luke (1948), coupled frequencies 48.15, 95.70, 243.7, 347.6 rad/s.
    om = GOLAND.modes.omega[:4]
    np.testing.assert_allclose(om, [48.15, 95.70, 243.7, 347.6], rtol=0.01)


def test_modes_are_mass_normalised_and_clamped():
    md = GOLAND.modes
    from flutter_env.aeroelastic.structure import assemble

    M, K = assemble(GOLAND.beam)
    v = md.shapes.nodal[3:]
    np.testing.assert_allclose(v.T @ M @ v, np.eye(md.n), atol=1e-9)
    z, dz = md.evaluate(np.array([0.3, 1.0]), np.array([0.0, 0.0]))
    np.testing.assert_allclose(z, 0.0, atol=1e-12)


def test_streamwise_slope_matches_finite_difference():
    # Reference: the analytic ∂z/∂x of the swept-beam kinematics against a central difference.
    from flutter_env.wings import NEWSOM

    md = NEWSOM.modes
    x = np.array([0.5, 0.9, 1.2])
    y = np.array([0.6, 1.4, 2.0])
    _, dz = md.evaluate(x, y)
    h = 1e-6
    zp, _ = md.evaluate(x + h, y)
    zm, _ = md.evaluate(x - h, y)
    np.testing.assert_allclose(dz, (zp - zm) / (2 * h), rtol=1e-5, atol=1e-8)


def test_user_modes_interpolate_plane_shapes():
    # a rigid pitch mode z = -(x - 0.25) is reproduced with its slope -1
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, size=(40, 2))
    z = -(pts[:, 0] - 0.25)[None]
    md = modes_from_arrays([3.0], [2.0], pts, z)
    zz, dz = md.evaluate(np.array([0.5]), np.array([0.5]))
    assert zz[0, 0] == pytest.approx(-0.25, abs=1e-8)
    assert dz[0, 0] == pytest.approx(-1.0, abs=1e-5)
    assert md.stiffness_matrix[0, 0] == pytest.approx(2.0 * (2 * math.pi * 3.0) ** 2)


@pytest.mark.parametrize("freq", [0.0, -1.0, float("nan")])
def test_non_positive_frequency_rejected(freq):
    with pytest.raises(FlutterInputError, match="frequencies_hz"):
        modes_from_arrays([freq], [1.0], np.zeros((3, 2)) + np.arange(3)[:, None], np.zeros((1, 3)))
