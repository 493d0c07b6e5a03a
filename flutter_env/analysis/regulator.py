"""Linear-quadratic regulator design on the paper's state space, and closed-loop analysis.

The paper's laws (its Eqs. 13–16): minimise J = ∫ (Xᵀ Q X + δᵀ R δ) dt subject to
Ẋ = A X + B δ; δ = K X with K = -R⁻¹ Bᵀ S and S the stabilising solution of
Aᵀ S + S A - S B R⁻¹ Bᵀ S + Q = 0 (python-control's ``lqr``).  With Q = 0 the law leaves
every stable eigenvalue in place and reflects each unstable one about the imaginary axis.
The partial-state law keeps the full-state gains on q̇ and q̈ and zeroes those on q: its
stability has to be checked, and is.

Sampled-data counterparts at a step dt: the continuous gains through a zero-order hold
(closed loop Φ + Γ K) and the discrete LQR (``control.dlqr``) on the exactly discretised
plant with the cost sampled as Q dt, R dt.

Sign convention: δ = K X (python-control returns the K of u = -K X; it is negated here).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aeroelastic import published
from flutter_env.aeroelastic.statespace import StateSpace
from flutter_env.analysis.gust import VON_KARMAN_SCALE, GustSpec
from flutter_env.analysis.spectral import default_band, rms_eq17


def _weights(N: int, Q: np.ndarray | float | None, R: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    Qm = np.zeros((N, N)) if Q is None else np.asarray(Q, dtype=float)
    if Qm.ndim == 0:
        Qm = float(Qm) * np.eye(N)
    if Qm.shape != (N, N):
        raise FlutterInputError(f"Q must be {N} x {N}, got shape {Qm.shape}")
    Rm = np.atleast_2d(np.asarray(R, dtype=float))
    if Rm.shape != (1, 1) or not Rm[0, 0] > 0:
        raise FlutterInputError(f"R must be a positive scalar (one control surface), got {R!r}")
    if not np.all(np.isfinite(Qm)) or np.min(np.linalg.eigvalsh(0.5 * (Qm + Qm.T))) < -1e-12 * max(1.0, abs(Qm).max()):
        raise FlutterInputError("Q must be finite, symmetric and positive semi-definite")
    return 0.5 * (Qm + Qm.T), Rm


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray | float | None, R: np.ndarray | float) -> np.ndarray:
    """Continuous LQR gain K (1 × N) of δ = K X (module docstring)."""
    import control

    Qm, Rm = _weights(A.shape[0], Q, R)
    K, _, _ = control.lqr(A, B, Qm, Rm)
    return -np.asarray(K, dtype=float).reshape(1, -1)


def dlqr_gain(Phi: np.ndarray, Gamma: np.ndarray, Q: np.ndarray | float | None, R: np.ndarray | float,
              dt: float) -> np.ndarray:
    """Discrete LQR gain of δ_k = K X_k on x_{k+1} = Φ x_k + Γ δ_k, cost Σ (xᵀ Q x + δᵀ R δ) dt."""
    import control

    Qm, Rm = _weights(Phi.shape[0], Q, R)
    K, _, _ = control.dlqr(Phi, Gamma, Qm * dt, Rm * dt)
    return -np.asarray(K, dtype=float).reshape(1, -1)


def displacement_states(ss: StateSpace) -> np.ndarray:
    """Indices of the modal displacements q in the state vector (the first n)."""
    return np.arange(ss.n)


def partial_state(K: np.ndarray, ss: StateSpace) -> np.ndarray:
    """The full-state gains with the displacement gains set to zero (the paper's Table 3 law);
    on a fit with several lags the aerodynamic lag states' gains too (q̇ and q̈ are what is left)."""
    Kp = np.array(K, dtype=float).reshape(1, -1)
    Kp[0, displacement_states(ss)] = 0.0
    Kp[0, 3 * ss.n:] = 0.0
    return Kp


def mode_weight(ss: StateSpace, mode: int, weight: float) -> np.ndarray:
    """Q with ``weight`` on the displacement of one mode (0-based) and zero elsewhere."""
    if not 0 <= int(mode) < ss.n:
        raise FlutterInputError(f"mode must lie in [0, {ss.n - 1}], got {mode}")
    Q = np.zeros((ss.n_states, ss.n_states))
    Q[int(mode), int(mode)] = check_positive("weight", weight) if weight != 0 else 0.0
    return Q


def damping_ratio(lam: complex) -> float:
    """ζ = -Re λ / |λ|."""
    return float(-lam.real / abs(lam)) if abs(lam) > 0 else 1.0


def flutter_mode(open_loop: np.ndarray, closed_loop: np.ndarray) -> tuple[complex, complex]:
    """(open-loop flutter root, its closed-loop counterpart): the open-loop root with the
    largest real part (upper half plane), and the closed-loop root nearest its mirror image
    -conj(λ) (where the Q = 0 law puts it)."""
    ol = np.asarray(open_loop)
    up = ol[ol.imag > 1e-6]
    lam = complex(up[np.argmax(up.real)])
    cl = np.asarray(closed_loop)
    cu = cl[cl.imag > 1e-6]
    target = complex(-lam.real, lam.imag) if lam.real > 0 else lam
    return lam, complex(cu[np.argmin(np.abs(cu - target))])


@dataclass(frozen=True)
class StabilityInterval:
    """Dynamic pressures (Pa) between which the loop with fixed gains is stable, around
    ``qbar_design``; ``upper_found`` False when no instability was met below ``ceiling``."""

    lower: float
    upper: float
    upper_found: bool
    ceiling: float
    qbar_design: float
    omega_upper: float | None


def _max_real(model, K: np.ndarray | None, qbar: float) -> tuple[float, complex]:
    ss = model.state_space(qbar)
    Acl = ss.A if K is None else ss.A + ss.B @ K
    lam = np.linalg.eigvals(Acl)
    i = int(np.argmax(lam.real))
    return float(lam.real[i]), complex(lam[i])


def _bisect(model, K, lo: float, hi: float, lo_stable: bool, tol: float = 1e-5) -> float:
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (_max_real(model, K, mid)[0] < 0) == lo_stable:
            lo = mid
        else:
            hi = mid
        if hi - lo <= tol * hi:
            break
    return 0.5 * (lo + hi)


def stability_interval(model, K: np.ndarray | None, qbar_design: float, ceiling: float | None = None,
                       n_grid: int = 200) -> StabilityInterval:
    """Closed-loop dynamic-pressure stability boundaries with the gains fixed at their design
    values (the paper's Figs. 5, 6, 8, 9 searched beyond 8.618 kPa).  The default ceiling
    is 5 × the open-loop flutter q̄ (documented in the report): above it the fitted
    aerodynamics are far outside their calibration.  Grid search and bisection."""
    qd = check_positive("qbar_design", qbar_design, "Pa")
    qf = model.flutter().qbar
    top = 5.0 * qf if ceiling is None else check_positive("ceiling", ceiling, "Pa")
    if _max_real(model, K, qd)[0] >= 0:
        raise FlutterInputError(f"the loop is unstable at its design q̄ = {qd:.6g} Pa")
    up = np.geomspace(qd, top, n_grid)
    upper, found, om = top, False, None
    for a, b in zip(up[:-1], up[1:]):
        if _max_real(model, K, b)[0] >= 0:
            upper, found = _bisect(model, K, a, b, True), True
            om = abs(_max_real(model, K, upper * (1 + 1e-6))[1].imag)
            break
    down = np.geomspace(qd, 1e-3 * qf, n_grid)
    lower = 0.0
    for a, b in zip(down[:-1], down[1:]):
        if _max_real(model, K, b)[0] >= 0:
            lower = _bisect(model, K, b, a, False)
            break
    return StabilityInterval(lower=lower, upper=upper, upper_found=found, ceiling=top, qbar_design=qd,
                             omega_upper=om)


def closed_loop_locus(model, K: np.ndarray | None, qbars: np.ndarray) -> np.ndarray:
    """Eigenvalues (n_q × N) of the loop with fixed gains at each dynamic pressure."""
    out = []
    for q in np.asarray(qbars, dtype=float):
        ss = model.state_space(q)
        out.append(np.linalg.eigvals(ss.A if K is None else ss.A + ss.B @ K))
    return np.array(out)


@dataclass(frozen=True)
class ActivityScale:
    """Ratio of the wing's partial-state (Q = 0) LQR rms per unit gust at the design point to
    the paper's (4.95 deg, 275.9 deg/s): the factor that carries the paper's allowable
    values and actuator limits over to a wing whose control activity differs."""

    delta: float
    rate: float
    rms_delta_deg: float
    rms_delta_rate_deg_s: float

    #: a wing whose two ratios both lie in this band is taken as the paper's: its limits and
    #: allowables are the paper's own, unscaled
    PAPER_BAND = (0.8, 1.25)

    @property
    def is_paper_scale(self) -> bool:
        lo, hi = self.PAPER_BAND
        return bool(lo <= self.delta <= hi and lo <= self.rate <= hi)

    @property
    def applied(self) -> tuple[float, float]:
        """The factors (δ, δ̇) that limits='auto' and the allowables use: 1 on a wing of the
        paper's scale (:attr:`is_paper_scale`), else the ratios."""
        return (1.0, 1.0) if self.is_paper_scale else (self.delta, self.rate)

    @property
    def allowable_delta_deg(self) -> float:
        return published.ALLOWABLE_RMS_DELTA_DEG * self.applied[0]

    @property
    def allowable_delta_rate_deg_s(self) -> float:
        return published.ALLOWABLE_RMS_RATE_DEG_S * self.applied[1]


@dataclass(frozen=True, eq=False)
class Q0Design:
    """The paper's two Q = 0 laws at ``qbar_ratio`` × q̄_F: the state space, the full-state
    gains, the partial-state gains, the unit von Kármán gust and the rms band (1.5 × the
    highest mode)."""

    ss: StateSpace
    full: np.ndarray
    partial: np.ndarray
    gust: object
    band: float


def q0_design(model, qbar_ratio: float = 1.5, scale: float | None = None) -> Q0Design:
    """:class:`Q0Design` of a model (gust scale length ``scale``, default 762 m)."""

    ss = model.state_space(check_positive("qbar_ratio", qbar_ratio) * model.flutter().qbar)
    K = lqr_gain(ss.A, ss.B, None, 1.0)
    band = default_band(model.structure.natural_frequencies)
    gust = GustSpec("von_karman", ss.velocity, 1.0, VON_KARMAN_SCALE if scale is None else scale, band)
    return Q0Design(ss=ss, full=K, partial=partial_state(K, ss), gust=gust, band=band)


def activity_scale(model, qbar_ratio: float = 1.5, scale: float | None = None) -> ActivityScale:
    """:class:`ActivityScale` of a model (von Kármán, rms band 1.5 × highest mode)."""
    d = q0_design(model, qbar_ratio, scale)
    r = rms_eq17(d.ss, d.partial, ["delta", "delta_rate"], d.gust, d.band)
    d, v = math.degrees(r["delta"]), math.degrees(r["delta_rate"])
    ref = published.PARTIAL_STATE
    return ActivityScale(delta=d / ref["rms_delta_deg"], rate=v / ref["rms_delta_rate_deg_s"], rms_delta_deg=d,
                         rms_delta_rate_deg_s=v)
