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


OBSERVATION_OF = {"open-loop": "partial", "lqr-full": "full", "lqr-partial": "partial", "lqr-weighted": "full"}


def _ci95(per: np.ndarray) -> list[float]:
    """Normal-approximation 95 % interval of the mean of per-episode values."""
    if per.size == 0:
        return [math.nan, math.nan]
    m = float(per.mean())
    h = 1.96 * float(per.std(ddof=1)) / math.sqrt(per.size) if per.size > 1 else math.nan
    return [m - h, m + h]


def run_episodes(policy_for, env_kwargs: dict, episodes: int = 10, duration: float = 10.0, seed: int = 0,
                 record: int = 0) -> dict:
    """Time-domain metrics of a policy over ``episodes`` episodes of ``duration`` seconds run
    side by side in the batched twin (episode i seeded ``seed + i``: common random numbers
    across controllers).  ``policy_for(venv)`` returns an object with ``predict(obs,
    deterministic=True)``.  Per-episode rms δ and δ̇ (deg, deg/s per m/s of gust intensity)
    are taken over surviving episodes; ``record`` > 0 keeps the first episode's δ and tip
    deflection histories (that many steps) for plots."""
    from flutter_env.envs.sb3 import make_vec_env

    n = int(episodes)
    if n < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kw = dict(env_kwargs)
    dt = float(kw.get("dt", 0.002))
    steps = int(round(float(duration) / dt))
    if steps < 1:
        raise ValueError(f"duration must be at least one step ({dt} s), got {duration}")
    venv = make_vec_env(n, seed=int(seed), max_episode_steps=steps + 1, **kw)
    obs = venv.reset()
    policy = policy_for(venv)
    core = venv.core
    sigma = core.sigma if core.sigma > 0 else 1.0
    alive = np.ones(n, dtype=bool)
    sq = np.zeros((2, n))
    peak = np.zeros((2, n))
    at_limit = np.zeros(n)
    returns = np.zeros(n)
    counted = np.zeros(n)
    hist = []
    for k in range(steps):
        action, _ = policy.predict(obs, deterministic=True)
        obs, rew, done, infos = venv.step(np.asarray(action, dtype=np.float32).reshape(n, 1))
        d, r = core.delta, core.delta_rate
        returns += np.where(alive, rew, 0.0)
        term = done & alive
        live = alive & ~term
        sq += np.where(live, np.stack([d, r]) ** 2, 0.0)
        peak = np.maximum(peak, np.where(live, np.abs(np.stack([d, r])), 0.0))
        lim = (np.abs(d) >= core.position_limit * (1 - 1e-9))
        if core.actuator == "limited":
            lim |= np.abs(r) >= core.rate_limit * (1 - 1e-9)
        at_limit += np.where(live, lim, 0.0)
        counted += live
        if record and k < record and alive[0]:  # the first episode only, up to its end
            tip0 = float(core.z[0, :core.n_plant // 3] @ core.tip_row)
            hist.append((float(d[0]), tip0, core.gust_at(0)))
        alive &= ~term
    surv = alive
    per = np.sqrt(sq[:, surv] / np.maximum(counted[surv], 1)) * (180 / math.pi) / sigma
    out = {"episodes": n, "duration_s": steps * dt, "seed": int(seed), "survival_rate": float(surv.mean()),
           "gust": core.gust, "gust_intensity_m_s": core.sigma, "actuator": core.actuator,
           "position_limit_deg": math.degrees(core.position_limit), "rate_limit_deg_s": math.degrees(core.rate_limit),
           "td_rms_delta_deg_per_mps": float(np.sqrt(np.mean(per[0] ** 2))) if surv.any() else None,
           "td_rms_delta_rate_deg_s_per_mps": float(np.sqrt(np.mean(per[1] ** 2))) if surv.any() else None,
           "td_rms_delta_deg_per_mps_ci95": _ci95(per[0]),
           "td_rms_delta_rate_deg_s_per_mps_ci95": _ci95(per[1]),
           "peak_delta_deg": float(np.degrees(peak[0].max())),
           "peak_delta_rate_deg_s": float(np.degrees(peak[1].max())),
           "limit_fraction": float(at_limit.sum() / max(counted.sum(), 1)),
           "mean_return": float(returns.mean())}
    if record:
        out["history"] = {"dt": dt, "delta_rad": [h[0] for h in hist], "tip_m": [h[1] for h in hist],
                          "w_g_m_s": [h[2] for h in hist]}
    return out


def evaluate_controller(name: str, wing, mach: float, qbar_ratio: float, env_kwargs: dict | None = None,
                        episodes: int = 10, duration: float = 10.0, seed: int = 0, boundary: bool = False,
                        policy=None) -> dict:
    """Every metric of ``flutter-bench evaluate`` for a named controller at one condition.

    Linear laws are designed at 1.5 × q̄_F and keep their gains; their frequency-domain keys
    come from Eq. 17 (continuous law, ideal actuator).  For every controller the sampled
    loop in the environment (its actuator and step) is linearised at trim
    (:mod:`agents.certificate`): ``closed_loop_max_abs_eig``, its continuous equivalent, the
    flutter-mode damping, effective gains, and the linearised stationary rms.  With
    ``episodes`` the time-domain metrics are added (:func:`run_episodes`)."""
    from gymnasium.utils import seeding

    from agents.certificate import certify, empirical_boundary, linearized_boundary, linearized_rms
    from agents.lqr import design_law
    from agents.policies import LINEAR, load_policy
    from flutter_env.envs.core import FlutterCore

    model = wing.model(mach)
    qf = model.flutter().qbar
    scale = activity_scale(model)
    learned = name not in LINEAR
    if learned:
        pol = load_policy(name) if policy is None else policy
        obs_mode = pol.observation
        out = {"controller": name, "wing": model.wing, "mach": model.mach, "design_qbar_pa": qbar_ratio * qf,
               "qbar_ratio": qbar_ratio, "open_loop_flutter_qbar_pa": qf,
               "allowable_delta_deg_per_mps": scale.allowable_delta_deg,
               "allowable_delta_rate_deg_s_per_mps": scale.allowable_rate_deg_s,
               "paper_allowable_delta_deg_per_mps": paper.ALLOWABLE_RMS_DELTA_DEG,
               "paper_allowable_delta_rate_deg_s_per_mps": paper.ALLOWABLE_RMS_RATE_DEG_S}
    else:
        law = design_law(name, model, 1.5)
        obs_mode = OBSERVATION_OF[name]
        out = {"controller": name, **linear_metrics(model, law.gains, qbar_ratio * qf, scale),
               "law_design_qbar_pa": law.qbar, "lqr_gains": law.gains[0].tolist()}
    env_kw = {"wing": wing, "mach": model.mach, "qbar_ratio": qbar_ratio, "observation": obs_mode,
              **(env_kwargs or {})}
    core = FlutterCore(1, **env_kw)
    core.reset_one(0, seeding.np_random(0)[0], None)

    def policy_for(venv):
        return pol if learned else law.bind(venv.observation_layout(), venv.position_limit)

    bound = policy_for(core)
    cert = certify(bound, core)
    cd = cert.as_dict()
    if learned:
        out.update(cd)
        # the effective gains beside the LQR laws' (rad per unit of q, q̇, q̈)
        for nm in ("lqr-full", "lqr-partial"):
            out[f"{nm}_gains"] = design_law(nm, model, 1.5).gains[0].tolist()
    else:
        out["closed_loop_max_abs_eig"] = cd["closed_loop_max_abs_eig"]
        out["sampled_closed_loop_max_real"] = cd["closed_loop_max_real"]
        out["sampled_flutter_mode_damping"] = cd["flutter_mode_damping"]
        out["effective_gains_plant"] = cd["effective_gains_plant"]
    out.update(linearized_rms(core, core.cond[0], cert))
    if episodes:
        out.update(run_episodes(policy_for, env_kw, episodes, duration, seed))
    if boundary:
        base_kw = {k: v for k, v in env_kw.items() if k != "qbar_ratio"}
        out["empirical_flutter_qbar_ratio"] = empirical_boundary(policy_for, base_kw)
        out["linearized_flutter_qbar_ratio"] = linearized_boundary(bound, core, model.mach)
    return out
