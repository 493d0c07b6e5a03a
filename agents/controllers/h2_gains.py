"""The H2 gains of the gust-augmented plant (the design of :mod:`agents.controllers.h2`'s laws,
whose docstring states the model and the cost), below both laws that use them: the H2 law
(:mod:`agents.controllers.h2`) and the Kalman law that carries them
(:mod:`agents.controllers.observer`).

    u = K ξ,   K = -(R + Bᵀ P B)⁻¹ (Bᵀ P A + Sᵀ),   P the stabilising solution of the DARE.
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
