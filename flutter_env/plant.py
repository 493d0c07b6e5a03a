"""The plant as a python-control ``StateSpace``: what the environment steps, for a designer.

Sampled (``dt`` given, the environment's zero-order/ramp hold), states x_k = [z_k, δ_k, δ_{k-1}]
with z = [X, x_f] (:mod:`flutter_env.envs.dynamics`), the small-signal actuator (no limit
active: :meth:`~flutter_env.envs.dynamics.Actuator.small_signal`):

    z_{k+1} = Φ z_k + Γ (S_δ δ_k + S_u u_k) + Γ_r (R_δ δ_k + R_u u_k) + L ξ_k
    δ_{k+1} = A_δ δ_k + A_u u_k
    y_k     = [o_k, δ_k, δ̇_k, tip_k, w_g,k],   δ̇_k = (δ_k - δ_{k-1}) / dt

inputs u (``delta_command``, rad: the environment's action × its command scale δ_c) and
ξ (``xi1`` …, unit normal draws a step); o the observation (its entries divided by the
environment's ``obs_scale``).  Continuous (``dt`` None): states z (and δ with an actuator
lag τ > 0), ż = A z + B δ + G n, with δ the input (``delta``, rad) or, with a lag,
δ' = (u - δ)/τ from ``delta_command``; n the unit white noise of the gust filter (``gust_noise``);
outputs the observation's plant part, δ (and δ̇ with a lag), the tip deflection and w_g.
"""

from __future__ import annotations

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.dynamics import augmented_plant


def _names(core: FlutterCore, n_filter: int) -> tuple[list[str], list[str]]:
    """(state names of z, names of the observation's entries)."""
    n = core.n_modes
    q = [f"q{i + 1}" for i in range(n)]
    lags = [f"lag{j}" for j in range(core.n_plant - 3 * n)]  # the states of lags 2..L
    states = q + [f"{s}_dot" for s in q] + [f"{s}_ddot" for s in q] + lags + [f"xf{j + 1}" for j in range(n_filter)]
    mode = core.obs_map.mode
    if mode == "sensors":
        obs = [f"accel{j + 1}" for j in range(core.obs_map.sensor_rows.shape[0])]
    elif mode == "partial":
        obs = [f"{s}_dot" for s in q] + [f"{s}_ddot" for s in q]
    else:
        obs = states[:core.n_plant]
    return states, [f"obs_{s}" for s in obs]


def _system_name(cfg: EnvConfig) -> str:
    """python-control's system name (no '.'): e.g. newsom_M0p9_q1p5."""
    return f"{cfg.wing.name}_M{cfg.mach:g}_q{cfg.qbar_ratio:g}".replace(".", "p").replace("-", "_")


def _fixed_config(wing, mach, qbar_ratio, dt, observation, actuator, env_kwargs) -> EnvConfig:
    kw = dict(env_kwargs, wing=wing, mach=mach, qbar_ratio=qbar_ratio, observation=observation, actuator=actuator)
    if dt is not None:
        kw["dt"] = dt
    cfg = EnvConfig.from_kwargs(**kw)
    for name in ("mach", "qbar_ratio", "authority", "actuator_lag"):
        if not isinstance(getattr(cfg, name), float):
            raise FlutterInputError(f"plant: {name} must be one number (one condition), got {getattr(cfg, name)!r}")
    if cfg.randomised_loop or cfg.nominal_loop != (1.0, 0):
        raise FlutterInputError("plant: loop_gain and loop_delay perturb a loop, not the plant; leave them at 1, 0")
    return cfg


def plant(wing="newsom", mach: float = 0.9, qbar_ratio: float = 1.5, *, dt: float | None = None,
          observation: str = "partial", actuator: str = "limited", **env_kwargs):
    """The linear plant the environment ``FlutterSuppression(wing=…, mach=…, qbar_ratio=…,
    observation=…, actuator=…, dt=…, **env_kwargs)`` steps (module docstring), as a
    ``control.StateSpace`` with named states, inputs and outputs: sampled at ``dt`` (s) when
    given, else continuous.  ``env_kwargs``: any other environment argument (gust, limits,
    obs_scale, sensors …)."""
    import control

    cfg = _fixed_config(wing, mach, qbar_ratio, dt, observation, actuator, env_kwargs)
    core = FlutterCore(1, cfg)
    cond = core.condition(cfg.mach, cfg.qbar if cfg.q_absolute else cfg.qbar_ratio)
    nz = cond.n_states
    zs, obs = _names(core, nz - core.n_plant)
    unit = core.obs_map.unit
    Co = np.zeros((len(obs), nz))
    Co[:, :core.n_plant] = core.obs_map.C / unit[:-2, None]
    tip = np.zeros(nz)
    tip[:core.tip_row.size] = core.tip_row
    if dt is not None:
        return _sampled(control, core, cond, zs, obs, Co, tip, unit)
    return _continuous(control, core, cfg, zs, obs, Co, tip, unit)


def _sampled(control, core, cond, zs, obs, Co, tip, unit):
    nz, dt, nr = cond.n_states, core.dt, core.nr
    S_d, S_u, R_d, R_u, A_d, A_u = core.actuator.small_signal()
    A = np.zeros((nz + 2, nz + 2))
    A[:nz, :nz] = cond.Phi
    A[:nz, nz] = cond.Gamma * S_d + cond.Gamma_r * R_d
    A[nz, nz] = A_d
    A[nz + 1, nz] = 1.0
    B = np.zeros((nz + 2, 1 + nr))
    B[:nz, 0] = cond.Gamma * S_u + cond.Gamma_r * R_u
    B[nz, 0] = A_u
    B[:nz, 1:] = cond.L[:, :nr]
    rate = np.zeros(nz + 2)
    rate[nz], rate[nz + 1] = 1.0 / dt, -1.0 / dt
    C = np.vstack([np.hstack([Co, np.zeros((len(obs), 2))]),
                   np.eye(1, nz + 2, nz) / unit[-2], rate / unit[-1],
                   np.eye(1, nz + 2, nz), rate, np.r_[tip, 0, 0], np.r_[cond.C_w, 0, 0]])
    outputs = obs + ["obs_delta", "obs_delta_rate", "delta", "delta_rate", "tip_deflection", "w_g"]
    return control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])), dt, states=zs + ["delta", "delta_prev"],
                      inputs=["delta_command"] + [f"xi{j + 1}" for j in range(nr)], outputs=outputs,
                      name=_system_name(core.config) + "_sampled")


def _continuous(control, core, cfg, zs, obs, Co, tip, unit):
    pl = augmented_plant(core.model(cfg.mach), cfg, cfg.mach, cfg.qbar if cfg.q_absolute else cfg.qbar_ratio)
    nz = pl.A.shape[0]
    G = np.zeros((nz, 1)) if pl.G is None else pl.G
    lag = core.actuator.lag if core.actuator.kind == "limited" else 0.0
    name = _system_name(cfg)
    if lag <= 0:  # δ the input
        C = np.vstack([Co, np.zeros((1, nz)), tip, pl.C_w])
        D = np.zeros((C.shape[0], 2))
        D[len(obs), 0] = 1.0
        return control.ss(pl.A, np.hstack([pl.B, G]), C, D, states=zs, inputs=["delta", "gust_noise"],
                          outputs=obs + ["delta", "tip_deflection", "w_g"], name=name)
    A = np.zeros((nz + 1, nz + 1))
    A[:nz, :nz] = pl.A
    A[:nz, nz] = pl.B[:, 0]
    A[nz, nz] = -1.0 / lag
    B = np.zeros((nz + 1, 2))
    B[nz, 0] = 1.0 / lag
    B[:nz, 1] = G[:, 0]
    C = np.vstack([np.hstack([Co, np.zeros((len(obs), 1))]), np.eye(1, nz + 1, nz), A[nz:nz + 1],
                   np.r_[tip, 0], np.r_[pl.C_w, 0]])
    D = np.zeros((C.shape[0], 2))
    D[len(obs) + 1, 0] = 1.0 / lag
    return control.ss(A, B, C, D, states=zs + ["delta"], inputs=["delta_command", "gust_noise"],
                      outputs=obs + ["delta", "delta_rate", "tip_deflection", "w_g"], name=name)
