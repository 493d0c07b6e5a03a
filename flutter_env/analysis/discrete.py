"""Exact discretisation of a linear system driven by a held command and by white noise.

For ẋ = A x + B u + G w with u held constant over each step (zero-order hold) and w white
noise of two-sided intensity W (E[w(t) w(τ)ᵀ] = W δ(t - τ)), the sampled system is

    x_{k+1} = Φ x_k + Γ u_k + v_k,     v_k ~ N(0, Q_d)
    Φ = e^{A dt},  Γ = ∫₀^dt e^{A s} ds B,  Q_d = ∫₀^dt e^{A s} G W Gᵀ e^{Aᵀ s} ds

Φ and Γ come from one matrix exponential of [[A, B], [0, 0]] dt; Q_d from Van Loan's
(1978) exponential of [[-A, G W Gᵀ], [0, Aᵀ]] dt = [[·, F12], [0, F22]]: Φ = F22ᵀ,
Q_d = F22ᵀ F12.  Nothing is approximated: the sampled states have exactly the statistics
of the continuous system at the sample instants.

The gust forming filters use W = π (the √(L/(πU)) scaling of the MIL-F-8785C filters), so that the output PSD is
|H(iω)|² one-sided.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flutter_env._validate import FlutterInputError, check_positive

WHITE_NOISE_INTENSITY = math.pi


@dataclass(frozen=True, eq=False)
class DiscreteSystem:
    """x_{k+1} = Phi x_k + Gamma u_k + noise_factor ξ_k, ξ_k ~ N(0, I) (Q_d = LLᵀ)."""

    Phi: np.ndarray
    Gamma: np.ndarray
    Qd: np.ndarray
    noise_factor: np.ndarray
    dt: float

    @property
    def n_states(self) -> int:
        return int(self.Phi.shape[0])

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.Phi)


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) of ẋ = A x + B u under a zero-order hold: expm([[A, B], [0, 0]] dt)."""
    dt = check_positive("dt", dt, "s")
    n, m = A.shape[0], B.shape[1]
    blk = np.zeros((n + m, n + m))
    blk[:n, :n] = A
    blk[:n, n:] = B
    E = scipy.linalg.expm(blk * dt)
    return E[:n, :n], E[:n, n:]


def ramp_hold(A: np.ndarray, B: np.ndarray, H: np.ndarray, dt: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γ, Γ_H, Γ_r) of ẋ = A x + B u + H w over one step, with w held and u moving
    linearly from u_k to u_{k+1}:

        x_{k+1} = Φ x_k + Γ u_k + Γ_r (u_{k+1} - u_k) + Γ_H w_k,
        Γ = ∫₀^dt e^{A s} ds B,  Γ_r = ∫₀^dt e^{A (dt - s)} B s/dt ds,

    all from one matrix exponential of [[A, B, H, 0], [0, 0, 0, 1/dt], [0, 0, 0, 0], [0, 0, 0, 0]] dt
    (u_{k+1} = u_k is the zero-order hold; one column each for B and H)."""
    dt = check_positive("dt", dt, "s")
    n = A.shape[0]
    blk = np.zeros((n + 3, n + 3))
    blk[:n, :n] = A
    blk[:n, n:n + 1] = B
    blk[:n, n + 1:n + 2] = H
    blk[n, n + 2] = 1.0 / dt
    E = scipy.linalg.expm(blk * dt)
    return E[:n, :n], E[:n, n:n + 1], E[:n, n + 1:n + 2], E[:n, n + 2:n + 3]


def van_loan(A: np.ndarray, G: np.ndarray, dt: float, intensity: float = WHITE_NOISE_INTENSITY
             ) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Q_d): the exact discrete noise covariance of ẋ = A x + G w over one step dt.

    Van Loan's exponential is taken over a sub-step h = dt/2^m short enough that e^{-A h}
    stays well scaled (‖A‖ h ≤ 1/2; the gust filters have poles at 10⁴ rad/s), then doubled
    exactly m times: Φ(2h) = Φ(h)², Q_d(2h) = Φ(h) Q_d(h) Φ(h)ᵀ + Q_d(h)."""
    dt = check_positive("dt", dt, "s")
    n = A.shape[0]
    S = intensity * G @ G.T
    norm = float(np.linalg.norm(A, 1)) * dt
    m = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    h = dt / 2**m
    blk = np.zeros((2 * n, 2 * n))
    blk[:n, :n] = -A
    blk[:n, n:] = S
    blk[n:, n:] = A.T
    E = scipy.linalg.expm(blk * h)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    for _ in range(m):
        Qd = Phi @ Qd @ Phi.T + Qd
        Phi = Phi @ Phi
    return Phi, 0.5 * (Qd + Qd.T)


def psd_factor(P: np.ndarray) -> np.ndarray:
    """L with L Lᵀ = P for a symmetric positive semi-definite P (eigen-decomposition, so a
    singular covariance such as noise entering few states is handled).  Columns are ordered
    by decreasing size; directions with variance below 1e-14 of the largest (below double
    precision) are zero, so that ``L[:, :rank]`` is the factor (see :func:`factor_rank`)."""
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    order = np.argsort(w)[::-1]
    w, V = w[order], V[:, order]
    tol = max(float(w.max(initial=0.0)), 0.0) * 1e-14
    if w.min(initial=0.0) < -1e-8 * max(float(np.abs(w).max(initial=0.0)), 1e-300):
        raise FlutterInputError(f"covariance is not positive semi-definite (eigenvalue {w.min():.3g})")
    w = np.where(w > tol, w, 0.0)
    return V * np.sqrt(w)


def factor_rank(L: np.ndarray) -> int:
    """Number of non-zero columns of a :func:`psd_factor` result."""
    return int(np.count_nonzero(np.any(L != 0.0, axis=0)))


def discretize(A: np.ndarray, B: np.ndarray, G: np.ndarray | None, dt: float,
               intensity: float = WHITE_NOISE_INTENSITY) -> DiscreteSystem:
    """Exact sampled system (module docstring); ``G`` None for no process noise."""
    Phi, Gamma = zoh(A, B, dt)
    if G is None or not np.any(G):
        Qd = np.zeros_like(A)
    else:
        _, Qd = van_loan(A, G, dt, intensity)
    return DiscreteSystem(Phi=Phi, Gamma=Gamma, Qd=Qd, noise_factor=psd_factor(Qd), dt=float(dt))


def stationary_covariance(A: np.ndarray, G: np.ndarray, intensity: float = WHITE_NOISE_INTENSITY) -> np.ndarray:
    """Steady-state covariance P of ẋ = A x + G w: A P + P Aᵀ + W G Gᵀ = 0 (A stable)."""
    lam = np.linalg.eigvals(A)
    if np.any(lam.real >= 0):
        raise FlutterInputError(
            f"no stationary covariance: the system has an eigenvalue with real part {lam.real.max():.4g} >= 0")
    P = scipy.linalg.solve_continuous_lyapunov(A, -intensity * G @ G.T)
    return 0.5 * (P + P.T)


def check_step(eigenvalues: np.ndarray, dt: float, samples_per_period: float = 4.0, what: str = "model") -> float:
    """Reject a step that samples the fastest oscillatory root fewer than
    ``samples_per_period`` times a period: require max |Im λ| dt <= 2π / samples_per_period.
    (Real roots are exact under the zero-order hold at any step.)"""
    dt = check_positive("dt", dt, "s")
    wmax = float(np.max(np.abs(np.imag(eigenvalues)), initial=0.0))
    limit = 2 * math.pi / samples_per_period
    if wmax * dt > limit:
        raise FlutterInputError(
            f"dt = {dt:.6g} s is too coarse for the {what}: its fastest root oscillates at {wmax:.4g} rad/s, "
            f"sampled {2 * math.pi / (wmax * dt):.2f} times a period; valid range dt <= {limit / wmax:.6g} s "
            f"({samples_per_period:g} samples a period)")
    return dt
