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
(``python -m benchmarks.design_choice``; the record in ``docs/decisions.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive

#: ρ (s²) per (law, Mach), chosen on the validation records (module docstring)
RATE_WEIGHT = {("lqg-gust", 0.7): 1e-7, ("lqg-gust", 0.9): 1e-6,
               ("h2-gust", 0.7): 1e-5, ("h2-gust", 0.9): 3.16e-6}
DEFAULT_RATE_WEIGHT = 1e-4


@dataclass(frozen=True, eq=False)
class H2Gains:
    """u = K ξ on ξ = [z, δ] and the design's matrices (module docstring)."""

    K: np.ndarray  # (nz + 1,)
    P: np.ndarray
    A: np.ndarray
    B: np.ndarray

    @property
    def closed_loop_eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A + self.B @ self.K[None, :])

    def cost(self, W: np.ndarray) -> float:
        """Full-information stationary cost tr(P W) for the noise covariance W on z."""
        nz = W.shape[0]
        return float(np.trace(self.P[:nz, :nz] @ W))


def design_model(Phi: np.ndarray, Gamma: np.ndarray, Gamma_r: np.ndarray, actuator) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) on ξ = [z, δ] with the command as input (module docstring)."""
    S_d, S_u, R_d, R_u, A_d, A_u = actuator.small_signal()
    nz = Phi.shape[0]
    A = np.zeros((nz + 1, nz + 1))
    A[:nz, :nz] = Phi
    A[:nz, nz] = Gamma * S_d + Gamma_r * R_d
    A[nz, nz] = A_d
    B = np.zeros((nz + 1, 1))
    B[:nz, 0] = Gamma * S_u + Gamma_r * R_u
    B[nz, 0] = A_u
    return A, B


def h2_gains(Phi: np.ndarray, Gamma: np.ndarray, Gamma_r: np.ndarray, actuator, rate_weight: float,
             delta_weight: float = 1.0) -> H2Gains:
    """The Riccati gains of the module docstring (``delta_weight`` the weight on E[δ²], 1)."""
    import scipy.linalg

    rho = check_positive("rate_weight", rate_weight, "s²")
    A, B = design_model(Phi, Gamma, Gamma_r, actuator)
    nz = Phi.shape[0]
    _, _, _, _, A_d, A_u = actuator.small_signal()
    w = rho / actuator.dt**2
    Q = np.zeros((nz + 1, nz + 1))
    Q[nz, nz] = float(delta_weight) + w * (A_d - 1.0) ** 2
    R = np.array([[w * A_u**2]])
    S = np.zeros((nz + 1, 1))
    S[nz, 0] = w * (A_d - 1.0) * A_u
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R, s=S)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise FlutterInputError(f"H2 design (rate_weight {rho:g} s²): the Riccati equation has no stabilising "
                                f"solution ({exc})") from None
    P = 0.5 * (P + P.T)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A + S.T)[0]
    return H2Gains(K=K, P=P, A=A, B=B)


def rate_weight_of(name: str, mach: float) -> float:
    """The chosen ρ of a law at a Mach number (the nearest tabulated Mach of that law)."""
    table = {m: v for (n, m), v in RATE_WEIGHT.items() if n == name}
    if not table:
        return DEFAULT_RATE_WEIGHT
    return table[min(table, key=lambda m: abs(m - mach))]


def design_h2(model, qbar_ratio: float, observation: str = "sensors", rate_weight: float | None = None,
              name: str | None = None):
    """The unbound H2 law at ``qbar_ratio`` × q̄_F: ``lqg-gust`` on the accelerometers (designed
    for the realistic 0.05 m/s² of noise), ``h2-gust`` on the partial state."""
    from agents.controllers.observer import KalmanLaw
    from flutter_env.config import REALISTIC_SENSOR_NOISE

    if observation not in ("sensors", "partial"):
        raise FlutterInputError(f"observation must be 'sensors' or 'partial' for the H2 law, got {observation!r}")
    name = name or ("lqg-gust" if observation == "sensors" else "h2-gust")
    qbar = check_positive("qbar_ratio", qbar_ratio) * model.flutter().qbar
    rho = rate_weight_of(name, model.mach) if rate_weight is None else check_positive("rate_weight", rate_weight,
                                                                                       "s²")
    return KalmanLaw(name=name, gains=np.zeros((1, 3 * model.n_modes)), mach=model.mach, qbar=qbar,
                     observation=observation, rate_weight=rho,
                     design_noise=REALISTIC_SENSOR_NOISE if observation == "sensors" else None)
