"""Discretisation, gust records and closed-loop rms (the turbulence issue)."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad
from scipy.signal import welch

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.structure import BeamShapes, assemble, root_bending_moment, uniform_beam
from flutter_env.analysis.discrete import check_step, discretize, psd_factor, stationary_covariance, van_loan
from flutter_env.analysis.gust import GustProcess, GustSpec, dryden_filter, filter_variance
from flutter_env.analysis.spectral import (
    augment_with_filter,
    closed_loop,
    default_band,
    frequency_response,
    output_map,
    rms_eq17,
    rms_lyapunov,
)


def _stabilising_law(ss):
    """Hand-built stable loop: Q = 0 Riccati gain (reflects the flutter root), displacement
    gains zeroed (the paper's partial-state structure)."""
    A, B = ss.A, ss.B
    X = scipy.linalg.solve_continuous_are(A, B, np.zeros_like(A), np.eye(1))
    K = -(B.T @ X)
    K[0, : ss.n] = 0.0
    assert np.linalg.eigvals(A + B @ K).real.max() < 0
    return K


@pytest.fixture(scope="module")
def design(newsom_models):
    m = newsom_models[0.9]
    ss = m.state_space(1.5 * m.flutter().qbar)
    band = default_band(m.structure.natural_frequencies)
    gust = GustSpec("von_karman", ss.velocity, band=band)
    return ss, _stabilising_law(ss), band, gust


def test_van_loan_against_quadrature():
    # Reference: Q_d = ∫₀^dt e^{As} π G Gᵀ e^{Aᵀs} ds by adaptive quadrature
    A = np.array([[0.0, 1.0], [-400.0, -2.0]])
    G = np.array([[0.0], [3.0]])
    dt = 0.01
    Phi, Qd = van_loan(A, G, dt)
    ref = np.array([[quad(lambda s, i=i, j=j: (scipy.linalg.expm(A * s) @ (math.pi * G @ G.T)
                                               @ scipy.linalg.expm(A.T * s))[i, j], 0, dt)[0]
                     for j in range(2)] for i in range(2)])
    np.testing.assert_allclose(Qd, ref, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(Phi, scipy.linalg.expm(A * dt), rtol=1e-12)


def test_discrete_noise_keeps_stationary_covariance():
    # Reference: for a stable system the exact sampled chain preserves the continuous
    # steady-state covariance, P = Φ P Φᵀ + Q_d (holds for the stiff 10⁴ rad/s filter poles too)
    f = GustSpec("von_karman", 265.0, band=560.0).filter()
    A, B, _, _ = f.state_space()
    P = stationary_covariance(A, B)
    for dt in (0.0005, 0.002, 0.05):
        d = discretize(A, np.zeros((A.shape[0], 0)), B, dt)
        np.testing.assert_allclose(d.Phi @ P @ d.Phi.T + d.Qd, P, rtol=1e-7, atol=1e-12 * np.abs(P).max())
        np.testing.assert_allclose(d.noise_factor @ d.noise_factor.T, d.Qd, atol=1e-12 * np.abs(P).max())


def test_gust_record_rms_matches_lyapunov():
    # Reference: the filter's Lyapunov variance.  The gust decorrelates over about
    # 1.339 L/U ≈ 3.8 s, so 64 stationary-started records of 300 s (19 200 s) are needed
    # for a standard error near 1 %; dt = 0.05 s is enough for the rms (exact sampling).
    spec = GustSpec("von_karman", 265.0, gust_intensity=1.5, band=560.0)
    proc = GustProcess.build(spec.filter(), 0.05)
    rec = proc.sample(6000, np.random.default_rng(7), n_records=64)
    assert np.sqrt(np.mean(rec**2)) == pytest.approx(math.sqrt(filter_variance(spec.filter())), rel=0.03)
    # stationary start: the first samples already have the field's intensity
    assert np.sqrt(np.mean(rec[:, 0] ** 2)) == pytest.approx(1.5, rel=0.3)


def test_gust_record_welch_psd_matches_exact_in_band():
    # Reference: the exact von Kármán PSD, averaged over 12 log-spaced bins from 15 rad/s
    # to the band top; dt = 0.5 ms keeps aliasing below 1 % at 560 rad/s
    spec = GustSpec("von_karman", 265.0, band=560.0)
    proc = GustProcess.build(spec.filter(), 0.0005)
    rec = proc.sample(2**15, np.random.default_rng(1), n_records=48)
    fr, P = welch(rec, fs=2000.0, nperseg=8192, axis=-1)
    om, phi = 2 * math.pi * fr, P.mean(axis=0) / (2 * math.pi)
    edges = np.geomspace(15.0, 560.0, 13)
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (om >= a) & (om < b)
        assert phi[sel].mean() / spec.psd(om[sel]).mean() == pytest.approx(1.0, abs=0.10), (a, b)


def test_eq17_agrees_with_lyapunov_on_the_fitted_filter(design):
    # Reference: a second method without quadrature (frequency-limited Gramian), within 2 %
    ss, K, band, gust = design
    outs = ["delta", "delta_rate", "q2", "tip_acceleration"]
    from flutter_env.wings import NEWSOM

    mo = NEWSOM.modal_outputs()
    a = rms_eq17(ss, K, outs, gust, band, mo, spectrum="filter")
    b = rms_lyapunov(ss, K, outs, gust, band, mo)
    np.testing.assert_allclose(a.rms, b.rms, rtol=0.02)
    # and the exact spectrum gives the same as the fitted filter (error 1e-4 in band)
    c = rms_eq17(ss, K, outs, gust, band, mo)
    np.testing.assert_allclose(c.rms, a.rms, rtol=1e-3)
    assert 0.98 < c.psd_fraction <= 1.0
    # the whole-axis Lyapunov rms of δ differs from the band-limited one by the tail only
    assert rms_lyapunov(ss, K, ["delta"], gust)["delta"] == pytest.approx(c["delta"], rel=0.01)


def test_time_domain_closed_loop_rms_matches_frequency_domain(design):
    # Reference: Eq. 17.  The slowest closed-loop root decays at about 1 1/s, so a 20 s
    # record of δ scatters by about ±11 % in rms; 64 stationary-started records (1280 s of
    # flight) bring the standard error to about 1.5 %, well inside the 5 % asked for.
    ss, K, band, gust = design
    Aa, Ga, _ = augment_with_filter(closed_loop(ss, K), ss.H, gust.filter())
    d = discretize(Aa, np.zeros((Aa.shape[0], 0)), Ga, 0.002)
    rng = np.random.default_rng(3)
    x = psd_factor(stationary_covariance(Aa, Ga)) @ rng.standard_normal((Aa.shape[0], 64))
    k = np.concatenate([K[0], np.zeros(Aa.shape[0] - ss.n_states)])
    acc = 0.0
    n = 10000
    for _ in range(n):
        acc += float(np.sum((k @ x) ** 2))
        x = d.Phi @ x + d.noise_factor @ rng.standard_normal(x.shape)
    sim = math.sqrt(acc / (n * 64))
    assert sim == pytest.approx(rms_eq17(ss, K, ["delta"], gust, band)["delta"], rel=0.05)


def test_white_noise_normalisation(design):
    # Reference: band-limited white noise Φ = σ²/Ω puts all of σ² in the band; a constant
    # output H_R = 1 (the gust itself, R = w_g through a unit feedthrough) has rms σ
    ss, K, band, _ = design
    white = GustSpec("white", ss.velocity, gust_intensity=2.0, band=band)
    res = rms_eq17(ss, K, ["delta", "delta_rate"], white, band)
    assert res.psd_fraction == pytest.approx(1.0, rel=1e-12)
    om = np.linspace(1e-3, band, 20001)
    H = frequency_response(ss, K, ["delta"], om)[0]
    ref = math.sqrt(np.trapezoid(np.abs(H) ** 2 * 4.0 / band, om))
    assert res["delta"] == pytest.approx(ref, rel=2e-3)


def test_outputs_follow_their_definitions(design):
    # Reference: δ̇ = K Ẋ, tip acceleration = r·q̈ (for the paper's form q̈ is a state)
    ss, K, _, _ = design
    r = np.arange(1.0, ss.n + 1)
    C, D = output_map(ss, K, ["delta_rate", "tip_deflection_ddot", "q3_dot"], {"tip_deflection": r})
    np.testing.assert_allclose(C[0], K[0] @ closed_loop(ss, K))
    np.testing.assert_allclose(C[1], np.concatenate([np.zeros(2 * ss.n), r]), atol=1e-9)
    assert D[1] == pytest.approx(0.0) and C[2, ss.n + 2] == 1.0
    with pytest.raises(FlutterInputError, match="unknown output 'lift'"):
        output_map(ss, K, ["lift"])
    with pytest.raises(FlutterInputError, match="closed loop is unstable"):
        rms_eq17(ss, None, ["delta"], GustSpec("von_karman", ss.velocity), 500.0)


def test_root_bending_moment_of_a_tip_load():
    # Reference: statics, a cantilever of length L under tip load P carries M_root = P L
    b = uniform_beam(2.0, 20, EI=100.0, GJ=50.0, m=1.0, I_alpha=0.1, e_cg=0.0)
    _, K = assemble(b)
    f = np.zeros(K.shape[0])
    f[-3] = 3.0
    u = np.linalg.solve(K, f)
    assert root_bending_moment(BeamShapes(b, np.concatenate([np.zeros(3), u])[:, None]))[0] == pytest.approx(6.0)


def test_step_check_and_gust_spec_validation():
    with pytest.raises(FlutterInputError, match="dt = 0.01 s is too coarse"):
        check_step(np.array([-1 + 372j]), 0.01)
    assert check_step(np.array([-1 + 372j]), 0.002) == 0.002
    with pytest.raises(FlutterInputError, match="gust kind must be one of"):
        GustSpec("kaimal", 200.0)
    with pytest.raises(FlutterInputError, match="gust_intensity must be >= 0"):
        GustSpec("dryden", 200.0, gust_intensity=-1.0)
    assert filter_variance(dryden_filter(100.0)) == pytest.approx(1.0, rel=1e-10)


def test_tabulated_input_sensitivity_reproduces_eq17_with_the_paper_inputs(newsom_models):
    # Reference: Eq. 17 (rms_eq17 on the paper's state space).  The direct frequency-response
    # sum with the paper's own input model gives the same rms; with the tabulated columns it
    # differs (the sensitivity the card reports)
    import math

    from flutter_env.analysis.gust import GustSpec
    from flutter_env.analysis.regulator import lqr_gain, partial_state
    from flutter_env.analysis.spectral import default_band, rms_eq17, rms_tabulated_inputs

    m = newsom_models[0.9]
    q = 1.5 * m.flutter().qbar
    ss = m.state_space(q)
    Kp = partial_state(lqr_gain(ss.A, ss.B, None, 1.0), ss)
    band = default_band(m.structure.natural_frequencies)
    g = GustSpec("von_karman", ss.velocity, 1.0, 762.0, band)
    ref = rms_eq17(ss, Kp, ["delta", "delta_rate"], g, band).rms
    same = rms_tabulated_inputs(m, Kp, q, g, band, inputs="paper", n_points=8000)
    assert same["rms_delta"] == pytest.approx(ref[0], rel=2e-3)
    assert same["rms_delta_rate"] == pytest.approx(ref[1], rel=2e-3)
    tab = rms_tabulated_inputs(m, Kp, q, g, band, n_points=2000)
    assert math.isfinite(tab["rms_delta"]) and abs(tab["rms_delta"] / ref[0] - 1) > 0.01
