"""State-space equations of the aeroelastic wing.

With the Roger fit Q(p) = A0 + A1 p + A2 p² + A3 p/(p + β) (one lag), τ = b/U (the
paper's c/2U) and q̄ = ½ρU², the equations of motion (the paper's Eq. 9)

    [M s² + K - q̄ Q_hh(τs)] q = q̄ Q_hd(τs) δ + (q̄/U) Q_hg(τs) w_g

multiplied through by the lag denominator (τs + β) give the paper's Eq. 10–11,

    F3 q⃛ + F2 q̈ + F1 q̇ + F0 q = R0 δ + T0 w_g
    F3 = τ(M - q̄τ²A2),  F2 = β(M - q̄τ²A2) - q̄τ²A1,
    F1 = τ(K - q̄A0) - q̄τβA1 - q̄τA3,  F0 = β(K - q̄A0),
    R0 = q̄βD0,  T0 = (q̄/U)βG0

where, as in the paper, the forces proportional to derivatives of δ and w_g are
neglected.  The states are X = [q, q̇, q̈] (the paper's Eq. 12).  The standard Roger
augmented-state realisation uses X = [q, q̇, x_a], ẋ_a = -(β/τ) x_a + A3 q̇, and has the
same eigenvalues; with ``inputs="paper"`` the inputs enter through the lag state so that
its transfer functions equal the paper's exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aeroelastic.rfa import RogerFit


@dataclass(frozen=True, eq=False)
class StructuralModel:
    """Generalised mass and stiffness matrices of the structure (n × n)."""

    M: np.ndarray
    K: np.ndarray
    labels: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        return int(self.M.shape[0])

    @property
    def natural_frequencies(self) -> np.ndarray:
        """ω (rad/s) from det(K - ω² M) = 0."""
        import scipy.linalg

        return np.sqrt(np.sort(scipy.linalg.eigvalsh(self.K, self.M)))


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Ẋ = A X + B δ + H w_g (the paper's Eq. 12); ``n`` modes, ``form`` 'paper' or 'roger'."""

    A: np.ndarray
    B: np.ndarray
    H: np.ndarray
    n: int
    form: str
    velocity: float
    density: float

    @property
    def qbar(self) -> float:
        return 0.5 * self.density * self.velocity**2

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def to_control(self, outputs: str = "states"):
        """python-control ``StateSpace`` with inputs [δ, w_g] and the states as outputs."""
        import control

        C = np.eye(self.n_states)
        D = np.zeros((self.n_states, 2))
        names = [f"q{i + 1}" for i in range(self.n)]
        if self.form == "paper":
            states = (names + [f"{s}_dot" for s in names] + [f"{s}_ddot" for s in names]
                      + [f"lag{j}" for j in range(self.n_states - 3 * self.n)])
        else:
            states = names + [f"{s}_dot" for s in names] + [f"lag{j}" for j in range(self.n_states - 2 * self.n)]
        return control.ss(self.A, np.hstack([self.B, self.H]), C, D, inputs=["delta", "w_g"],
                          states=states, outputs=states)


def _check_flow(velocity: float, density: float) -> tuple[float, float]:
    return (check_positive("velocity", velocity, "m/s"), check_positive("density", density, "kg/m^3"))


def paper_state_space(structure: StructuralModel, fit: RogerFit, velocity: float, density: float) -> StateSpace:
    """The paper's realisation, states [q, q̇, q̈] (module docstring, Eqs. 9–12)."""
    U, rho = _check_flow(velocity, density)
    if fit.n_lags != 1:
        raise FlutterInputError(f"the paper's [q, q̇, q̈] form needs one lag, the fit has {fit.n_lags}")
    n = structure.n
    qb = 0.5 * rho * U * U
    tau = fit.b_ref / U
    beta = float(fit.betas[0])
    A0, A1, A2, A3 = (fit.motion(i) for i in range(4))
    Mt = structure.M - qb * tau**2 * A2
    F3 = tau * Mt
    F2 = beta * Mt - qb * tau**2 * A1
    F1 = tau * (structure.K - qb * A0) - qb * tau * beta * A1 - qb * tau * A3
    F0 = beta * (structure.K - qb * A0)
    R0 = qb * beta * fit.control(0)
    T0 = qb / U * beta * fit.gust(0)
    inv = np.linalg.inv(F3)
    Z, I = np.zeros((n, n)), np.eye(n)
    A = np.block([[Z, I, Z], [Z, Z, I], [-inv @ F0, -inv @ F1, -inv @ F2]])
    B = np.vstack([np.zeros((2 * n, 1)), inv @ R0])
    H = np.vstack([np.zeros((2 * n, 1)), inv @ T0])
    return StateSpace(A=A, B=B, H=H, n=n, form="paper", velocity=U, density=rho)


def roger_state_space(structure: StructuralModel, fit: RogerFit, velocity: float, density: float,
                      inputs: str = "paper", input_lag: int = 0) -> StateSpace:
    """Standard Roger augmented-state realisation X = [q, q̇, x_a1 … x_aL].

    ``inputs="paper"``: δ and w_g drive lag state ``input_lag`` (j), ẋ_aj += (β_j/τ)(D0 δ +
    G0 w_g/U): the steady forces through the lag β_j/(τs + β_j), their derivative terms
    neglected, which is the paper's input model exactly for one lag.  ``"quasi-steady"``: the
    steady forces q̄ D0 δ + (q̄/U) G0 w_g act directly."""
    U, rho = _check_flow(velocity, density)
    n = structure.n
    nl = fit.n_lags
    qb = 0.5 * rho * U * U
    tau = fit.b_ref / U
    Mt = structure.M - qb * tau**2 * fit.motion(2)
    inv = np.linalg.inv(Mt)
    I = np.eye(n)
    N = (2 + nl) * n
    A = np.zeros((N, N))
    A[:n, n:2 * n] = I
    A[n:2 * n, :n] = -inv @ (structure.K - qb * fit.motion(0))
    A[n:2 * n, n:2 * n] = inv @ (qb * tau * fit.motion(1))
    B = np.zeros((N, 1))
    H = np.zeros((N, 1))
    for j in range(nl):
        sl = slice((2 + j) * n, (3 + j) * n)
        A[n:2 * n, sl] = qb * inv
        A[sl, sl] = -(fit.betas[j] / tau) * I
        A[sl, n:2 * n] = fit.motion(3 + j)
    if inputs == "paper":
        j = check_input_lag(input_lag, nl)
        sl = slice((2 + j) * n, (3 + j) * n)
        B[sl] = (fit.betas[j] / tau) * fit.control(0)
        H[sl] = (fit.betas[j] / tau) * fit.gust(0) / U
    elif inputs == "quasi-steady":
        B[n:2 * n] = inv @ (qb * fit.control(0))
        H[n:2 * n] = inv @ (qb / U * fit.gust(0))
    else:
        raise FlutterInputError(f"inputs must be 'paper' or 'quasi-steady', got {inputs!r}")
    return StateSpace(A=A, B=B, H=H, n=n, form="roger", velocity=U, density=rho)


def check_input_lag(input_lag: int, n_lags: int) -> int:
    if not isinstance(input_lag, (int, np.integer)) or not 0 <= input_lag < n_lags:
        raise FlutterInputError(f"input_lag must be an integer in [0, {n_lags - 1}], got {input_lag!r}")
    return int(input_lag)


def lag_state_space(structure: StructuralModel, fit: RogerFit, velocity: float, density: float,
                    input_lag: int = 0) -> StateSpace:
    """The paper's layout for any number of lags: X = [q, q̇, q̈, x_a2 … x_aL].

    The Roger realisation with the paper's inputs (through lag ``input_lag``) in the states
    z = T X_R, where q̈ = M̃⁻¹[-(K - q̄A0) q + q̄τA1 q̇ + q̄ Σ_j x_aj] (M̃ = M - q̄τ²A2) takes the
    place of x_a1 (invertible in x_a1 for q̄ > 0): A = T A_R T⁻¹, B = T B_R, H = T H_R.  Same
    eigenvalues and transfer functions as the Roger form; for one lag, the paper's Eq. 12
    (:func:`paper_state_space`, to rounding)."""
    r = roger_state_space(structure, fit, velocity, density, inputs="paper", input_lag=input_lag)
    n, N = structure.n, r.n_states
    T = np.eye(N)
    T[2 * n:3 * n, :] = r.A[n:2 * n, :]  # the q̈ row of the Roger form (no input enters it)
    A = T @ np.linalg.solve(T.T, r.A.T).T
    return StateSpace(A=A, B=T @ r.B, H=T @ r.H, n=n, form="paper", velocity=r.velocity, density=r.density)
