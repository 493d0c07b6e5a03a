"""LQR laws and the paper's study (the LQR issue)."""

import json
import math

import numpy as np
import pytest

from agents.controllers.linear import LinearLaw, design_law, weight_sweeps
from flutter_env.analysis.gust import GustSpec
from flutter_env.analysis.regulator import lqr_gain, partial_state, stability_interval
from flutter_env.analysis.spectral import default_band, rms_eq17, rms_sampled


@pytest.fixture(scope="module")
def laws(newsom_models):
    return {(mach, name): design_law(name, m) for mach, m in newsom_models.items()
            for name in ("lqr-full", "lqr-partial", "lqr-weighted")}


@pytest.mark.parametrize("mach", [0.9, 0.7])
def test_q0_reflects_unstable_eigenvalues(newsom_models, mach):
    # Reference: with Q = 0 the LQR reflects each unstable root about the imaginary axis and
    # leaves the stable ones (the paper's Table 2 shows exactly this)
    m = newsom_models[mach]
    ss = m.state_space(1.5 * m.flutter().qbar)
    ol = np.linalg.eigvals(ss.A)
    assert ol.real.max() > 0
    expected = np.where(ol.real > 0, -ol.real + 1j * ol.imag, ol)
    cl = np.linalg.eigvals(ss.A + ss.B @ lqr_gain(ss.A, ss.B, None, 1.0))
    for e in expected:
        assert np.min(np.abs(cl - e)) <= 1e-6 * abs(e)


@pytest.mark.parametrize("mach", [0.9, 0.7])
@pytest.mark.parametrize("name", ["lqr-full", "lqr-partial", "lqr-weighted"])
def test_shipped_laws_stable_and_raise_flutter_qbar_50pct(newsom_models, laws, mach, name):
    # Reference: the paper's design goal, +50 % flutter q̄; stability computed
    m = newsom_models[mach]
    law = laws[(mach, name)]
    assert law.eigenvalues.real.max() < 0
    si = stability_interval(m, law.gains, law.qbar)
    qf = m.flutter().qbar
    assert si.upper >= 1.5 * qf and si.lower < 0.5 * qf


def test_partial_law_reads_only_rates(laws):
    law = laws[(0.9, "lqr-partial")]
    assert min(law.reads) >= 5 and np.all(law.gains[0, :5] == 0)
    full = laws[(0.9, "lqr-full")]
    np.testing.assert_allclose(partial_state(full.gains, type("S", (), {"n": 5})())[0, 5:], law.gains[0, 5:])


@pytest.mark.parametrize("mach", [0.9, 0.7])
def test_zoh_at_env_step_stable_and_close_to_continuous(newsom_models, laws, mach):
    # Reference: the continuous-time Eq. 17 rms; the sampled loop's rms by a discrete Lyapunov solve.
    # The full-state law is within 2 % at the environment's step (measured 0.14 %).  The
    # partial-state law is not: its flutter mode keeps only ζ ≈ 0.015 on this wing (the
    # paper's 0.15), so the hold's half-step delay moves the rms by -8.4 % (Mach 0.9) and
    # -6.5 % (Mach 0.7) at dt = 2 ms; the weighted law by +1.6 % / +2.5 %.  What is tested
    # for them: stability at 2 ms and first-order convergence (error halves with dt).
    m = newsom_models[mach]
    for name in ("lqr-full", "lqr-partial", "lqr-weighted"):
        law = laws[(mach, name)]
        ss = m.state_space(law.qbar)
        band = default_band(m.structure.natural_frequencies)
        g = GustSpec("von_karman", ss.velocity, band=band)
        cont = rms_eq17(ss, law.gains, ["delta"], g, band)["delta"]
        assert np.abs(design_law(name, m, dt=0.002, discrete="zoh").eigenvalues).max() < 1
        errs = [rms_sampled(ss, law.gains, g, dt) / cont - 1 for dt in (0.002, 0.001, 0.0005)]
        if name == "lqr-full":
            assert abs(errs[0]) < 0.02
        else:
            assert abs(errs[0]) < 0.10
            ratios = (errs[0] / errs[1], errs[1] / errs[2])
            assert all(r > 1.6 and r < 2.4 for r in ratios), ratios


def test_dlqr_law_stable_and_reflects(newsom_models):
    # Reference: discrete Q = 0 LQR mirrors unstable z-plane roots into the unit circle (z -> 1/z̄)
    m = newsom_models[0.9]
    law = design_law("lqr-full", m, dt=0.002, discrete="dlqr")
    assert np.abs(law.eigenvalues).max() < 1
    from flutter_env.analysis.discrete import zoh

    ss = m.state_space(law.qbar)
    z_ol = np.linalg.eigvals(zoh(ss.A, ss.B, 0.002)[0])
    unstable = z_ol[np.abs(z_ol) > 1]
    for z in unstable:
        assert np.min(np.abs(law.eigenvalues - 1 / np.conj(z))) < 1e-6


def test_weight_sweeps_white_noise_monotone(newsom_models):
    # Reference: the paper's Fig. 11, white noise: rms δ falls monotonically as R grows
    m = newsom_models[0.9]
    ss = m.state_space(1.5 * m.flutter().qbar)
    sw = weight_sweeps(m, ss, R_grid=np.geomspace(1e-4, 1e4, 17), Q_grid=np.geomspace(1e-4, 1e6, 11))
    assert sw["white_R_monotone_decreasing"]
    # whether the von Kármán minimum appears is reported, not forced
    assert isinstance(sw["von_karman_R_minimum_interior"], bool)


def test_predict_interface(laws):
    law: LinearLaw = laws[(0.9, "lqr-partial")]
    x = np.linspace(-1, 1, 15) * 1e-3
    a, s = law.predict(x)
    assert a == pytest.approx(float(law.gains[0] @ x)) and s is None
    layout = [None] * 5 + list(range(10))
    bound = law.bind(layout, action_scale=0.01)
    obs = np.concatenate([x[5:], [0.0]])
    a2, _ = bound.predict(obs)
    assert a2.shape == (1,) and a2[0] == pytest.approx(np.clip(float(law.gains[0] @ x) / 0.01, -1, 1), rel=1e-6)
    with pytest.raises(ValueError, match="does not contain"):
        laws[(0.9, "lqr-full")].bind(layout, 0.01)


def test_evaluate_command_json(capsys):
    from benchmarks.cli import main

    assert main(["evaluate", "--controller", "lqr-partial", "--mach", "0.9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("closed_loop_max_real", "flutter_mode_damping", "closed_loop_flutter_qbar_pa",
                "rms_delta_deg_per_mps", "rms_delta_rate_deg_s_per_mps", "allowable_delta_deg_per_mps",
                "allowable_delta_rate_deg_s_per_mps", "within_allowable", "open_loop_eigenvalues",
                "closed_loop_eigenvalues", "design_qbar_pa", "open_loop_flutter_qbar_pa"):
        assert key in out
    assert len(out["closed_loop_eigenvalues"]) == 15 and out["closed_loop_max_real"] < 0
    # the partial-state law defines the activity scale (its rms over the paper's 4.95 deg); on
    # newsom the scale lies in [0.8, 1.25], so the allowable is the paper's own 6.57 deg
    assert out["rms_delta_deg_per_mps"] == pytest.approx(out["activity_scale_delta"] * 4.95, rel=1e-6)
    assert 0.8 <= out["activity_scale_delta"] <= 1.25
    assert out["allowable_delta_deg_per_mps"] == pytest.approx(6.57)
    assert out["allowable_delta_rate_deg_s_per_mps"] == pytest.approx(656.6)
    assert out["within_allowable"] is True
    assert main(["evaluate", "--controller", "lqr-bogus"]) == 2
    assert "unknown controller 'lqr-bogus'" in capsys.readouterr().err


def test_paper_report_writes_every_figure(tmp_path):
    from benchmarks.report.paper import build_report
    from flutter_env.wings import NEWSOM

    data = build_report(NEWSOM, tmp_path, progress=False)
    for n in list(range(1, 13)):
        assert f"fig{n}" in data["figures"] and (tmp_path / data["figures"][f"fig{n}"]).stat().st_size > 5000
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["mach"]["0.9"]["laws"]["lqr-partial"]["closed_loop_max_real"] < 0
    md = (tmp_path / "report.md").read_text()
    assert "| rms δ, partial state | 4.95 deg/(m/s) |" in md and "Table 3" in md
    assert math.isfinite(rep["mach"]["0.7"]["design_qbar_pa"])
