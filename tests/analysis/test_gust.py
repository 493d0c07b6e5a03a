"""Gust spectra and forming filters (part of the turbulence issue)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from flutter_env._validate import FlutterInputError
from flutter_env.analysis.gust import dryden_filter, dryden_psd, filter_variance, von_karman_filter, von_karman_psd


@pytest.mark.parametrize("velocity", [0.7 * 152.88, 0.9 * 152.88, 0.9 * 295.07])
def test_von_karman_filter_matches_exact_psd_in_band(velocity):
    # Reference: the exact MIL-F-8785C von Kármán PSD, ±5 % over
    # 0 < ω <= 1.5 x the highest mode frequency of newsom (59.3 Hz)
    band = 1.5 * 2 * math.pi * 59.30
    f = von_karman_filter(velocity, omega_band=band)
    om = np.logspace(-4, math.log10(band), 3000)
    err = np.abs(f.psd(om) / von_karman_psd(om, velocity) - 1)
    assert err.max() < 0.05
    assert f.order >= 5  # the published 3rd/4th-order forms miss by ~50 % here


def test_filter_state_space_equals_transfer_function():
    f = von_karman_filter(265.0, omega_band=560.0)
    A, B, C, D = f.state_space()
    for w in (0.1, 3.0, 70.0, 500.0):
        h = (C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D)[0, 0]
        assert h == pytest.approx(f.response(np.array([w]))[0], rel=1e-9)
    num, den = f.tf()
    s = 70j
    assert np.polyval(num, s) / np.polyval(den, s) == pytest.approx(f.response(np.array([70.0]))[0], rel=1e-9)


def test_von_karman_psd_integrates_to_variance():
    # Reference: ∫₀^∞ Φ dω = σ_w² (the MIL-F-8785C normalisation)
    val, _ = quad(lambda w: von_karman_psd(np.array([w]), 250.0, gust_intensity=2.0)[0], 0, np.inf, limit=400)
    assert val == pytest.approx(4.0, rel=1e-4)
    assert filter_variance(von_karman_filter(250.0, gust_intensity=2.0)) == pytest.approx(4.0, rel=0.01)


def test_dryden_exact_variance_and_filter():
    # Reference: the Dryden filter's |H|² equals the Dryden PSD exactly, variance σ_w²
    f = dryden_filter(200.0, gust_intensity=1.5)
    om = np.logspace(-3, 3, 50)
    np.testing.assert_allclose(f.psd(om), dryden_psd(om, 200.0, gust_intensity=1.5), rtol=1e-12)
    assert filter_variance(f) == pytest.approx(1.5**2, rel=1e-10)


def test_bad_velocity_rejected():
    with pytest.raises(FlutterInputError, match="velocity must be > 0"):
        von_karman_psd(np.array([1.0]), 0.0)
