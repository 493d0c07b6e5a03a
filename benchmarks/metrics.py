"""Metrics of a control law on the aeroelastic model.

Frequency domain (linear and linearised laws): closed-loop eigenvalues at the design
condition, flutter-mode damping, the closed-loop stability boundary in q̄ with the gains
fixed, and rms δ, δ̇ per unit rms gust by Eq. 17 (von Kármán, L = 762 m; band 1.5 × the
highest mode) against the paper's allowable values and the paper-equivalent ones
(:class:`flutter_env.lqr.ActivityScale`).
"""

from __future__ import annotations

import math

import numpy as np

from flutter_env import paper
from flutter_env.gust import VON_KARMAN_SCALE, GustSpec
from flutter_env.lqr import activity_scale, damping_ratio, flutter_mode, stability_interval
from flutter_env.spectral import default_band, rms_eq17


def _pairs(eigs: np.ndarray) -> list[list[float]]:
    e = np.asarray(eigs)
    e = e[np.lexsort((e.imag, e.real))]
    return [[float(v.real), float(v.imag)] for v in e]


def linear_metrics(model, K: np.ndarray, qbar: float, scale=None, ceiling: float | None = None) -> dict:
    """The frequency-domain keys of ``flutter-bench evaluate`` for δ = K X at ``qbar``."""
    ss = model.state_space(qbar)
    qf = model.flutter().qbar
    ol = np.linalg.eigvals(ss.A)
    cl = np.linalg.eigvals(ss.A + ss.B @ K)
    scale = activity_scale(model) if scale is None else scale
    out = {"wing": model.wing, "mach": model.mach, "design_qbar_pa": qbar, "qbar_ratio": qbar / qf,
           "open_loop_flutter_qbar_pa": qf, "velocity_m_s": ss.velocity, "density_kg_m3": ss.density,
           "closed_loop_max_real": float(cl.real.max()),
           "open_loop_eigenvalues": _pairs(ol), "closed_loop_eigenvalues": _pairs(cl),
           "allowable_delta_deg_per_mps": scale.allowable_delta_deg,
           "allowable_delta_rate_deg_s_per_mps": scale.allowable_rate_deg_s,
           "paper_allowable_delta_deg_per_mps": paper.ALLOWABLE_RMS_DELTA_DEG,
           "paper_allowable_delta_rate_deg_s_per_mps": paper.ALLOWABLE_RMS_RATE_DEG_S,
           "activity_scale_delta": scale.delta, "activity_scale_rate": scale.rate}
    lam, lam_cl = flutter_mode(ol, cl)
    out["flutter_mode_damping"] = damping_ratio(lam_cl)
    out["flutter_mode_eigenvalue"] = [lam_cl.real, lam_cl.imag]
    stable = out["closed_loop_max_real"] < 0
    if stable:
        si = stability_interval(model, K, qbar, ceiling)
        out["closed_loop_flutter_qbar_pa"] = si.upper if si.upper_found else None
        out["closed_loop_flutter_found"] = si.upper_found
        out["closed_loop_search_ceiling_pa"] = si.ceiling
        out["closed_loop_stable_from_qbar_pa"] = si.lower
        band = default_band(model.structure.natural_frequencies)
        res = {}
        for kind in ("von_karman", "white"):
            g = GustSpec(kind, ss.velocity, 1.0, VON_KARMAN_SCALE, band)
            r = rms_eq17(ss, K, ["delta", "delta_dot"], g, band)
            res[kind] = (math.degrees(r["delta"]), math.degrees(r["delta_dot"]), r.psd_fraction)
        out["rms_delta_deg_per_mps"], out["rms_delta_rate_deg_s_per_mps"], out["psd_fraction"] = res["von_karman"]
        out["white_noise_rms_delta_deg_per_mps"], out["white_noise_rms_delta_rate_deg_s_per_mps"], _ = res["white"]
        out["within_allowable"] = bool(out["rms_delta_deg_per_mps"] <= scale.allowable_delta_deg
                                       and out["rms_delta_rate_deg_s_per_mps"] <= scale.allowable_rate_deg_s)
    else:
        out.update({"closed_loop_flutter_qbar_pa": None, "closed_loop_flutter_found": None,
                    "rms_delta_deg_per_mps": None, "rms_delta_rate_deg_s_per_mps": None, "within_allowable": False})
    return out
