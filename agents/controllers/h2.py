"""The H2 (LQG) law on the gust-augmented plant: ``lqg-gust`` (accelerometers) and ``h2-gust``
(partial state: q̇, q̈).

Design model: the environment's sampled wing and von Kármán gust filter at the design point,
z = [X, gust filter] (:func:`flutter_env.envs.dynamics.sample_condition`), with the deflection
as a state, ξ = [z, δ], and the command u (rad) as the input, through the actuator's
small-signal form (:meth:`flutter_env.envs.dynamics.Actuator.small_signal`):

    z' = Φ z + (Γ S_δ + Γ_r R_δ) δ + (Γ S_u + Γ_r R_u) u,     δ' = A_δ δ + A_u u.

Cost (per step, stationary): J = E[δ²] + ρ E[δ̇²] with δ̇ = (δ' - δ)/dt, i.e. the quadratic
form ξᵀ Q ξ + 2 ξᵀ S u + R u² with

    Q = e_δ e_δᵀ (1 + w (A_δ - 1)²),   S = e_δ w (A_δ - 1) A_u,   R = w A_u²,   w = ρ / dt².

The gains u = K ξ, K = -(R + Bᵀ P B)⁻¹ (Bᵀ P A + Sᵀ), come from the stabilising solution P of
the discrete Riccati equation (``scipy.linalg.solve_discrete_are``); the full-information cost
is tr(P W) with W the gust's sampled noise covariance.  With no weight on the wing's states the
law stabilises flutter at the least control: the unstable flutter root z_f is moved to its
mirror 1/z̄_f (the Q = 0 property of the paper's Table 2 law, here in discrete time).

The law acts on the estimate ẑ of the steady-state Kalman filter of
:mod:`agents.controllers.observer` (the gust filter's states included) and the measured δ:
u = K_z ẑ + k_δ δ.  Its rate weight ρ is a design choice made on validation records
(``flutter-bench design-choice``; the record in ``docs/decisions.md``).
"""

from __future__ import annotations

import numpy as np

from agents.controllers.h2_gains import (
    DEFAULT_RATE_WEIGHT,
    RATE_WEIGHT,
    H2Gains,
    design_model,
    h2_gains,
    rate_weight_of,
)
from agents.controllers.observer import KalmanLaw
from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.arguments import REALISTIC_SENSOR_NOISE

__all__ = ["DEFAULT_RATE_WEIGHT", "RATE_WEIGHT", "H2Gains", "design_h2", "design_model", "h2_gains", "rate_weight_of"]


def design_h2(model, qbar_ratio: float, observation: str = "sensors", rate_weight: float | None = None,
              name: str | None = None):
    """The unbound H2 law at ``qbar_ratio`` × q̄_F: ``lqg-gust`` on the accelerometers (designed
    for the realistic 0.05 m/s² of noise), ``h2-gust`` on the partial state."""
    if observation not in ("sensors", "partial"):
        raise FlutterInputError(f"observation must be 'sensors' or 'partial' for the H2 law, got {observation!r}")
    name = name or ("lqg-gust" if observation == "sensors" else "h2-gust")
    qbar = check_positive("qbar_ratio", qbar_ratio) * model.flutter().qbar
    rho = rate_weight_of(name, model.mach) if rate_weight is None else check_positive("rate_weight", rate_weight,
                                                                                       "s²")
    return KalmanLaw(name=name, gains=np.zeros((1, model.state_space(qbar).n_states)), mach=model.mach, qbar=qbar,
                     observation=observation, rate_weight=rho,
                     design_noise=REALISTIC_SENSOR_NOISE if observation == "sensors" else None)
