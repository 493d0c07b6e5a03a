"""The one evaluation path: every metric of a control law at one condition.

:func:`analyse_cell` gives the analytic keys of a law bound once to its environment, at one
condition: the sampled loop in the environment (its actuator and step) linearised at trim
(:mod:`agents.certificate`): ``closed_loop_max_abs_eig``, its continuous equivalent, the
flutter-mode damping, the effective gains and the linearised stationary rms.  Linear laws add
the frequency-domain keys of the continuous law (:func:`linear_metrics`: closed-loop
eigenvalues, the flutter-mode damping, the stability interval in q̄ with the gains fixed, and
rms δ, δ̇ per unit gust by Eq. 17 — von Kármán, L = 762 m, band 1.5 × the highest mode — and
white noise).  The time-domain keys come from the engine (:mod:`flutter_env.evaluation.engine`):
:func:`evaluate_cell` (``flutter-bench evaluate``) runs one cell, the suite all cells of a
law at a Mach number in one batch.

:func:`closed_loop_boundary` gives the boundaries of a law with its design fixed: the survival
boundary read from the survival curve (:func:`flutter_env.evaluation.runs.survival_curve`) and the
small-signal (closed-loop flutter) boundary: analytic for the LQR laws (root locus of the
continuous loop), the linearised sampled loop for the others.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium.utils import seeding

from agents.certificate import certify, linearized_boundary, linearized_rms
from agents.controllers.interface import Controller
from agents.controllers.linear import design_law
from agents.margins import command_loop, margin_curve, margins
from flutter_env.analysis.gust import VON_KARMAN_SCALE, GustSpec
from flutter_env.analysis.regulator import activity_scale, damping_ratio, flutter_mode, stability_interval
from flutter_env.analysis.spectral import default_band, rms_eq17
from flutter_env.envs.core import FlutterCore
from flutter_env.evaluation.engine import run_batch
from flutter_env.evaluation.episodes import Cell, summarise
from flutter_env.evaluation.runs import PROTOCOL, EvaluationProtocol, bind_policy, survival_curve


def _pairs(eigs: np.ndarray) -> list[list[float]]:
    e = np.asarray(eigs)
    e = e[np.lexsort((e.imag, e.real))]
    return [[float(v.real), float(v.imag)] for v in e]


def eq17_rms(model, K: np.ndarray, qbar: float, spectrum: str = "von_karman") -> tuple[float, float, float]:
    """(rms δ deg, rms δ̇ deg/s, in-band PSD fraction) per m/s of gust by Eq. 17 for δ = K X."""
    ss = model.state_space(qbar)
    band = default_band(model.structure.natural_frequencies)
    g = GustSpec(spectrum, ss.velocity, 1.0, VON_KARMAN_SCALE, band)
    r = rms_eq17(ss, K, ["delta", "delta_rate"], g, band)
    return math.degrees(r["delta"]), math.degrees(r["delta_rate"]), r.psd_fraction


def linear_metrics(model, K: np.ndarray, qbar: float, scale=None, ceiling: float | None = None,
                   protocol: EvaluationProtocol = PROTOCOL, analytic_boundary: bool = True) -> dict:
    """The frequency-domain keys of ``flutter-bench evaluate`` for δ = K X at ``qbar``
    (``analytic_boundary`` False: without the stability interval)."""
    ss = model.state_space(qbar)
    qf = model.flutter().qbar
    ol = np.linalg.eigvals(ss.A)
    cl = np.linalg.eigvals(ss.A + ss.B @ K)
    scale = activity_scale(model) if scale is None else scale
    out = {"wing": model.wing, "mach": model.mach, "design_qbar_pa": qbar, "qbar_ratio": qbar / qf,
           "open_loop_flutter_qbar_pa": qf, "velocity_m_s": ss.velocity, "density_kg_m3": ss.density,
           "closed_loop_max_real": float(cl.real.max()),
           "open_loop_eigenvalues": _pairs(ol), "closed_loop_eigenvalues": _pairs(cl),
           **allowables(scale, protocol),
           "activity_scale_delta": scale.delta, "activity_scale_rate": scale.rate}
    lam, lam_cl = flutter_mode(ol, cl)
    out["flutter_mode_damping"] = damping_ratio(lam_cl)
    out["flutter_mode_eigenvalue"] = [lam_cl.real, lam_cl.imag]
    stable = out["closed_loop_max_real"] < 0
    if stable:
        if analytic_boundary:
            si = stability_interval(model, K, qbar, ceiling)
            out["closed_loop_flutter_qbar_pa"] = si.upper if si.upper_found else None
            out["closed_loop_flutter_found"] = si.upper_found
            out["closed_loop_search_ceiling_pa"] = si.ceiling
            out["closed_loop_stable_from_qbar_pa"] = si.lower
        d, r, frac = eq17_rms(model, K, qbar)
        out["rms_delta_deg_per_mps"], out["rms_delta_rate_deg_s_per_mps"], out["psd_fraction"] = d, r, frac
        wd, wr, _ = eq17_rms(model, K, qbar, "white")
        out["white_noise_rms_delta_deg_per_mps"], out["white_noise_rms_delta_rate_deg_s_per_mps"] = wd, wr
        out["within_allowable"] = bool(out["rms_delta_deg_per_mps"] <= scale.allowable_delta_deg
                                       and out["rms_delta_rate_deg_s_per_mps"] <= scale.allowable_delta_rate_deg_s)
    else:
        out.update({"closed_loop_flutter_qbar_pa": None, "closed_loop_flutter_found": None,
                    "rms_delta_deg_per_mps": None, "rms_delta_rate_deg_s_per_mps": None, "within_allowable": False})
    return out


def allowables(scale, protocol: EvaluationProtocol = PROTOCOL) -> dict:
    """The paper-equivalent allowables (the paper's × the applied activity scale: 1 on a wing
    of the paper's scale, :attr:`ActivityScale.applied`) and the paper's own."""
    fd, fr = scale.applied
    return {"allowable_delta_deg_per_mps": protocol.paper_allowable_delta_deg_per_mps * fd,
            "allowable_delta_rate_deg_s_per_mps": protocol.paper_allowable_delta_rate_deg_s_per_mps * fr,
            "paper_allowable_delta_deg_per_mps": protocol.paper_allowable_delta_deg_per_mps,
            "paper_allowable_delta_rate_deg_s_per_mps": protocol.paper_allowable_delta_rate_deg_s_per_mps}


def trim_core(env_kwargs: dict) -> FlutterCore:
    """One copy of the environment at its condition, reset on seed 0: what linearisations use."""
    core = FlutterCore(1, **env_kwargs)
    core.reset_one(0, seeding.np_random(0)[0], None)
    return core


def law_core(law, mach: float, qbar_ratio: float = PROTOCOL.design_margin,
             protocol: EvaluationProtocol = PROTOCOL) -> FlutterCore:
    """:func:`trim_core` for ``law`` at (Mach, q̄ ratio): its observation, the protocol's sensors."""
    return trim_core({"mach": mach, "qbar_ratio": qbar_ratio, "observation": law.observation,
                      **protocol.observation_kwargs(law.observation)})


def is_linear_law(controller) -> bool:
    """A law given by its gains on the plant state (the LQR family): Eq. 17 applies to it (the
    law's own ``state_feedback``)."""
    return bool(getattr(controller, "state_feedback", False))


def analyse_cell(controller: Controller, name: str, model, bound, core: FlutterCore, qbar_ratio: float,
                 gust_intensity: float = 1.0, protocol: EvaluationProtocol = PROTOCOL,
                 analytic_boundary: bool = True) -> dict:
    """The analytic keys (module docstring) of ``controller`` (``bound``: the same law bound to
    ``core``, the environment at its nominal actuator) at q̄ ratio × q̄_F and σ_w."""
    qf = model.flutter().qbar
    scale = activity_scale(model)
    linear = is_linear_law(controller)
    if linear:
        out = {"controller": name, **linear_metrics(model, controller.gains, qbar_ratio * qf, scale,
                                                    protocol=protocol, analytic_boundary=analytic_boundary),
               "law_design_qbar_pa": controller.qbar, "lqr_gains": controller.gains[0].tolist()}
    else:
        out = {"controller": name, "wing": model.wing, "mach": model.mach, "design_qbar_pa": qbar_ratio * qf,
               "qbar_ratio": qbar_ratio, "open_loop_flutter_qbar_pa": qf, **allowables(scale, protocol)}
    cond = core.condition(model.mach, qbar_ratio, gust_intensity)
    cert = certify(bound, core, cond)
    cd = cert.as_dict()
    if linear:
        out["closed_loop_max_abs_eig"] = cd["closed_loop_max_abs_eig"]
        out["sampled_closed_loop_max_real"] = cd["closed_loop_max_real"]
        out["sampled_flutter_mode_damping"] = cd["flutter_mode_damping"]
        out["effective_gains_plant"] = cd["effective_gains_plant"]
    else:
        out.update(cd)
    out.update(linearized_rms(core, cond, cert))
    out.update(margin_keys(margins(command_loop(core, cond, cert.controller))))
    return out


def margin_keys(m) -> dict:
    """The loop margins at the actuator command as result keys (:mod:`agents.margins`)."""
    return {"gain_margin_up_db": m.gain_margin_up_db, "gain_margin_down_db": m.gain_margin_down_db,
            "phase_margin_deg": m.phase_margin_deg, "delay_margin_ms": m.delay_margin_ms,
            "disk_margin_alpha": m.disk_alpha, "disk_gain_margin_db": m.disk_gain_margin_db,
            "unstable_open_loop_poles": m.unstable_open_loop_poles, "margins_note": m.note}


def reference_gains(model, protocol: EvaluationProtocol = PROTOCOL) -> dict:
    """The LQR laws' gains (rad per unit of q, q̇, q̈), printed beside a learned law's effective gains."""
    return {f"{nm}_gains": design_law(nm, model, protocol.design_margin).gains[0].tolist()
            for nm in ("lqr-full", "lqr-partial")}


def evaluate_cell(controller: Controller, name: str, wing, mach: float, qbar_ratio: float,
                  env_kwargs: dict | None = None, episodes: int = PROTOCOL.ladder_episodes,
                  duration: float = PROTOCOL.ladder_duration_s, seed: int = PROTOCOL.reporting_seed,
                  boundary: bool = False,
                  protocol: EvaluationProtocol = PROTOCOL, analytic_boundary: bool = True) -> dict:
    """Every metric of a controller at one condition (module docstring): the analytic keys,
    ``episodes`` × ``duration`` s through the engine (seeds ``seed`` on), and with
    ``boundary`` the survival curve and small-signal boundary."""
    model = wing.model(mach)
    env_kw = {"wing": wing, "mach": model.mach, "qbar_ratio": qbar_ratio, "observation": controller.observation,
              **protocol.observation_kwargs(controller.observation), **(env_kwargs or {})}
    core = trim_core(env_kw)
    bound = controller.for_env(core)
    sigma = core.config.gust_intensity
    out = analyse_cell(controller, name, model, bound, core, qbar_ratio, sigma, protocol, analytic_boundary)
    if not is_linear_law(controller):
        out.update(reference_gains(model, protocol))
    if episodes:
        eps, stats = run_batch(bound, core.config, [Cell(qbar_ratio, sigma)], int(episodes), duration, seed,
                               bound=True)
        out.update({**summarise(eps[0]).to_json(), "seed": int(seed), "gust_intensity_m_s": sigma,
                    "actuator": core.actuator.kind, "position_limit_deg": math.degrees(core.position_limit),
                    "rate_limit_deg_s": math.degrees(core.rate_limit), "episode_data": eps[0].to_json(),
                    "engine": stats.to_json()})
    if boundary:
        base = {k: v for k, v in env_kw.items() if k != "qbar_ratio"}
        out["boundaries"] = closed_loop_boundary(controller, name, wing, mach, base, seed, protocol, bound=bound)
    return out


def closed_loop_boundary(controller: Controller, name: str, wing, mach: float, env_kwargs: dict, seed: int = 0,
                         protocol: EvaluationProtocol = PROTOCOL, progress=None, coarse: dict | None = None,
                         bound=None, refined_steps: int | None = None) -> dict:
    """The boundaries of a law with its design fixed (module docstring): the survival boundary
    (q̄ ratio at which the Wilson 95 % lower bound of survival over the protocol's boundary
    episodes is still ≥ its level) with its curve, and the small-signal boundary (no limit
    active): Eq. 17's continuous loop for the LQR laws, the linearised sampled loop otherwise.
    ``coarse``: the ladder's survivor counts from a batch already run (``bound``: the law bound
    to the environment of ``env_kwargs``, used as it is); with ``refined_steps`` they include
    the refinement (:func:`flutter_env.evaluation.runs.survival_curve`)."""
    model = wing.model(mach)
    qf = model.flutter().qbar
    kw = {"wing": getattr(wing, "name", wing), "mach": mach, "observation": controller.observation,
          **{k: v for k, v in env_kwargs.items() if k not in ("wing", "mach", "observation", "qbar_ratio")}}
    emp = survival_curve(controller if bound is None else bound, kw, protocol, seed=seed, progress=progress,
                         coarse=coarse, bound=bound is not None, refined_steps=refined_steps)
    top = protocol.boundary_ladder[1]
    res = {"survival_boundary_ratio": emp["qbar_ratio"], "survival_boundary_found": emp["found"],
           "survival_boundary_ceiling_ratio": top, "survival_boundary_bracket": emp["bracket"], "empirical": emp,
           "method": (f"survival boundary: q̄ ratio at which ≥ {protocol.boundary_level:.0%} of "
                      f"{protocol.boundary_episodes} × {protocol.boundary_duration_s:g} s episodes survive "
                      f"(Wilson 95 % lower bound)")}
    if is_linear_law(controller):
        if name == "open-loop":
            small = {"qbar_ratio": 1.0, "found": True, "method": "open-loop flutter"}
        else:
            si = stability_interval(model, controller.gains, controller.qbar, protocol.linear_ceiling * qf)
            small = {"qbar_ratio": si.upper / qf if si.upper_found else None, "found": si.upper_found,
                     "method": "continuous loop, gains fixed (Eq. 17's model)"}
    core = FlutterCore(1, **kw, qbar_ratio=protocol.design_margin)
    law = bind_policy(controller, core) if bound is None else bound
    if not is_linear_law(controller):
        small = {**linearized_boundary(law, core, mach, hi=protocol.linear_ceiling),
                 "method": "linearised sampled loop, design fixed"}
    res["small_signal"] = small
    res["small_signal_boundary_ratio"] = small["qbar_ratio"]
    curve = margin_curve(law, core, mach, protocol.ladder_ratios, design_ratio=protocol.design_margin)
    res["margins"] = curve
    res["robust_mil_boundary_ratio"] = curve["robust_mil_boundary_ratio"]
    res["robust_disk_boundary_ratio"] = curve["robust_disk_boundary_ratio"]
    res["robust_mil_status"], res["robust_disk_status"] = curve["robust_mil_status"], curve["robust_disk_status"]
    return res
