"""The default wing ``newsom`` against the paper's published numbers, and the air variant.

Reference: the paper's published numbers (:mod:`flutter_env.aeroelastic.published`: modes, flutter
points, Tables 1 and 3, the rms control activity), with the tolerances of
:mod:`flutter_env.aeroelastic.calibration`.  A target the calibration does not meet is listed in
``NEWSOM_MISSES`` with its measured value and held to that value, so that a regression fails.
"""

import math
import warnings

import numpy as np
import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.calibration import (
    compare_with_paper,
    design_point,
    pair_roots,
    published_roots,
    split_roots,
)
from flutter_env.wings import NEWSOM, NEWSOM_AIR
from flutter_env.wings.newsom import FREON12_SPEED_OF_SOUND, NEWSOM_MISSES


@pytest.fixture(scope="module")
def rows():
    return {r.name: r for r in compare_with_paper(NEWSOM)}


def test_every_target_met_or_held_to_its_documented_miss(rows):
    targets = [r for r in rows.values() if r.tolerance is not None]
    assert len(targets) == 44
    for r in targets:
        if r.name in NEWSOM_MISSES:
            assert not r.met, f"{r.name} is now met: take it off NEWSOM_MISSES"
            assert r.wing == pytest.approx(NEWSOM_MISSES[r.name], rel=2e-3, abs=2e-3), r.name
        else:
            assert r.met, f"{r.name}: paper {r.paper:.5g}, wing {r.wing:.5g}, tolerance {r.tolerance}"
    assert set(NEWSOM_MISSES) <= set(rows)


def test_activity_within_the_paper_band_so_limits_are_the_paper_own(rows):
    from flutter_env.envs import FlutterSuppressionEnv

    env = FlutterSuppressionEnv()
    s = env.activity_scale
    assert s.is_paper_scale and 0.8 <= s.delta <= 1.25 and 0.8 <= s.rate <= 1.25
    assert math.degrees(env.position_limit) == pytest.approx(12.0)
    assert math.degrees(env.rate_limit) == pytest.approx(1200.0)
    scaled = FlutterSuppressionEnv(limits="scaled")
    assert math.degrees(scaled.position_limit) == pytest.approx(12.0 * s.delta)


def test_mesh_surface_and_gas():
    # Reference: the paper's 8 boxes on a 20 %-chord surface; panel aspect ratio ≤ 4
    # (the doublet-lattice modelling rule); Freon-12 a = sqrt(γ R T) at 298.15 K
    mesh = NEWSOM.mesh
    assert mesh.n == 118 and mesh.n_surface == 8
    assert mesh.aspect_ratios().max() <= 4.0
    assert NEWSOM.hinge_fraction == pytest.approx(0.8)
    assert FREON12_SPEED_OF_SOUND == pytest.approx(152.9, abs=0.1)
    assert NEWSOM.speed_of_sound == FREON12_SPEED_OF_SOUND
    surf = mesh.on_surface
    assert np.unique(mesh.strip[surf]).size == 2  # 2 spanwise x 4 chordwise


def test_one_lag_root_for_both_mach_numbers(newsom_models):
    # the fit at Mach 0.7 takes β = k_F of Mach 0.9 (lag_mach); its lag pole β U / b then
    # scales with U, as the paper's Table 1 real roots do (ratio 0.78 = 0.7 / 0.9)
    b9, b7 = newsom_models[0.9].fit.betas, newsom_models[0.7].fit.betas
    assert b7 == pytest.approx(b9, rel=1e-12)
    assert b9[0] == pytest.approx(newsom_models[0.9].flutter().k_reduced, rel=1e-3)


def test_root_pairing_recovers_a_permutation():
    # an independent check of the pairing: the paper's roots, shuffled and perturbed by 1 %,
    # pair back with themselves
    p = published_roots(1, 0.9)
    rng = np.random.default_rng(0)
    w = p[rng.permutation(p.size)] * 1.01
    eig = np.concatenate([w, np.conj(w[np.abs(w.imag) > 0])])
    for a, b in pair_roots(p, eig):
        assert b == pytest.approx(a * 1.01)
    cx, re = split_roots(eig, 5)
    assert cx[0] == pytest.approx(complex(13.909, 70.004) * 1.01)
    assert re.size == 5


def test_air_variant_reproduces_the_earlier_wing():
    # Reference: the figures measured on the earlier default wing (now ``newsom-air``):
    # root-locus flutter 4.985 kPa / 67.01 rad/s (Mach 0.9), 6.383 kPa / 74.95 rad/s (0.7);
    # partial-state rms 0.0973 deg and 7.05 deg/s per m/s at Mach 0.9
    m9 = NEWSOM_AIR.model(0.9)
    fp = m9.flutter()
    assert fp.qbar == pytest.approx(4985, rel=2e-3) and fp.omega == pytest.approx(67.01, rel=2e-3)
    fp7 = NEWSOM_AIR.model(0.7).flutter()
    assert fp7.qbar == pytest.approx(6383, rel=2e-3) and fp7.omega == pytest.approx(74.95, rel=2e-3)
    p = design_point(NEWSOM_AIR, 0.9)
    assert p.rms_partial[0] == pytest.approx(0.0973, rel=5e-3)
    assert p.rms_partial[1] == pytest.approx(7.05, rel=5e-3)
    assert NEWSOM_AIR.mesh.n == 119


@pytest.mark.parametrize("kw,match", [
    ({"speed_of_sound": 0.0}, "speed_of_sound"),
    ({"speed_of_sound": -150.0}, "speed_of_sound"),
    ({"fixed_density": -1.0}, "fixed_density"),
    ({"cs_span_end": 1.2}, "span_end"),
    ({"cs_span_start": -0.1}, "span_start"),
    ({"hinge_fraction": 1.0}, "hinge_fraction"),
    ({"mach_numbers": (0.9, 1.0)}, "mach"),
    ({"lag_mach": 0.8}, "lag_mach"),
    ({"span_stations": (0.0, 0.5, 1.0)}, "span_stations"),
    ({"n_chord_aft": 7}, "n_chord_aft"),
])
def test_bad_wing_parameters_named(kw, match):
    with pytest.raises(FlutterInputError, match=match):
        assert NEWSOM.with_overrides(**kw).mesh is None


def test_box_aspect_ratio_over_4_warns():
    w = NEWSOM.with_overrides(span_stations=(), n_span=4, n_chord=10, n_chord_surface=4, n_chord_aft=0,
                              cs_span_start=0.5, cs_span_end=1.0)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        assert w.mesh.n > 0
    assert any("aspect ratio" in str(r.message) for r in rec)
