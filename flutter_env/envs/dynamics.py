"""One set of dynamics: the sampled wing, its actuator, its observation and its reward.

Every consumer — the single environment, the batched twins, the local stability
certificate, the linearised rms and the evaluation runner — uses these objects; none
re-derives them.

Plant (the paper's Eq. 12, X = [q, q̇, q̈]) with the gust forming filter x_f, z = [X, x_f]:

    z_{k+1} = Φ z_k + Γ s_k + Γ_r r_k + Γ_w w_k + L ξ_k,    ξ_k ~ N(0, I)

where the actuator turns the command u_k = δ_max clip(a_k, -1, 1) into the deflection's
start value s_k and its ramp r_k = δ_{k+1} - s_k over the step (:class:`Actuator`):

    ideal:    δ_{k+1} = u_k,  s_k = u_k,  r_k = 0          (zero-order hold)
    limited:  δ_{k+1} = δ_k + sat_{δ̇_max dt}(α (u_k - δ_k)),  s_k = δ_k,  r_k = δ_{k+1} - δ_k
              (α = 1 - e^{-dt/τ} with a first-order lag τ, else 1)

The small-signal form (no limit active) of both is linear in (δ_k, u_k):
s_k = S_δ δ_k + S_u u_k, r_k = R_δ δ_k + R_u u_k, δ_{k+1} = A_δ δ_k + A_u u_k
(:meth:`Actuator.small_signal`), from which :func:`loop_matrix` closes any linear
controller around the sampled wing.

Observation o = [C_o X, δ_k, δ̇_k] with δ̇_k = (δ_k - δ_{k-1})/dt (:class:`ObservationMap`),
clamped to ±1e9 (a non-finite entry of a diverged state becomes +1e9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic import published
from flutter_env.analysis.discrete import (
    check_step,
    factor_rank,
    psd_factor,
    ramp_hold,
    stationary_covariance,
    van_loan,
)
from flutter_env.analysis.gust import GustSpec
from flutter_env.analysis.regulator import activity_scale
from flutter_env.analysis.spectral import default_band

#: the largest action magnitude taken (and clipped to ±1, counted in ``info``); beyond it an
#: action is an error, not a command
ACTION_MAX = 1e3


def check_action(action) -> float:
    """One action as a float (:func:`check_actions` for one copy; a float32 array of one value,
    what an agent hands the single environment, without the array round trip)."""
    if type(action) is np.ndarray and action.size == 1 and action.dtype.kind == "f":
        return action.item()  # float32 → the Python float of the same value
    return float(check_actions(action, 1)[0])


def check_actions(actions, n: int) -> np.ndarray:
    """Actions as n floats; anything but real numbers (None, text, booleans, complex) or the
    wrong count is an error naming the value and the valid range."""
    arr = np.asarray(actions)
    if arr.dtype.kind not in "fiu":
        text = repr(actions)
        raise FlutterInputError(f"action must be real numbers in [-1, 1] (one per copy), got "
                                f"{text[:60] + ('...' if len(text) > 60 else '')} of dtype {arr.dtype}")
    if arr.size != n:
        raise FlutterInputError(f"action must hold {n} value{'s' if n > 1 else ''}, got shape {arr.shape}")
    return arr.astype(float).reshape(n)


# -- the actuator ---------------------------------------------------------------------------

def advance_actuator(kind: str, d0: np.ndarray, a: np.ndarray, scale: float, pos, rate_step, alpha,
                     lagged) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Arrays (δ_{k+1}, s_k, r_k, rate saturated) of the module docstring's actuator for
    actions ``a`` (finite): u = clip(δ_c clip(a, ±1), ±δ_max) with δ_c = ``scale``; the
    limits ``pos``, ``rate_step`` (δ̇_max dt), ``alpha`` and ``lagged`` (τ > 0) scalars or
    one per copy (domain randomisation)."""
    u = np.minimum(np.maximum(a, -1.0), 1.0) * scale
    if np.any(scale > pos):
        u = np.minimum(np.maximum(u, -pos), pos)
    if kind == "ideal":
        return u, u, np.zeros_like(u), np.zeros(u.shape, dtype=bool)
    target = np.where(lagged, d0 + alpha * (u - d0), u) if np.ndim(lagged) else (
        d0 + alpha * (u - d0) if lagged else u)
    want = target - d0
    inc = np.minimum(np.maximum(want, -rate_step), rate_step)
    # between δ_k and the (in-range) target: inside the position limit
    return d0 + inc, d0, inc, inc != want


@dataclass(frozen=True)
class Actuator:
    """Command → deflection over one step (module docstring).  Limits in rad and rad/s.

    ``command_scale`` (rad, 0: the position limit) is the deflection an action of ±1 asks
    for.  An actuator of reduced authority (``authority`` < 1: both limits × authority) keeps
    the rated command scale, so the same action asks for the same deflection and only
    saturates sooner: u = clip(δ_c clip(a, -1, 1), ±δ_max)."""

    kind: str  # "ideal" | "limited"
    position_limit: float
    rate_limit: float
    lag: float
    dt: float
    command_scale: float = 0.0

    @property
    def scale(self) -> float:
        """The deflection (rad) of an action of 1."""
        return self.command_scale or self.position_limit

    @property
    def alpha(self) -> float:
        """Fraction of the command error closed in one step: 1 - e^{-dt/τ}, or 1 without lag."""
        return 1.0 if self.lag <= 0 else 1.0 - math.exp(-self.dt / self.lag)

    def advance(self, d0: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays: (δ_{k+1}, s_k, r_k, rate saturated) for actions ``a`` (already finite)."""
        return advance_actuator(self.kind, d0, a, self.scale, self.position_limit, self.rate_limit * self.dt,
                                self.alpha, self.lag > 0)

    def advance_scalar(self, d0: float, a: float) -> tuple[float, float, float, bool]:
        """:meth:`advance` in Python floats (the single environment's fast path; the same
        arithmetic, tested equal over every configuration)."""
        u = min(max(a, -1.0), 1.0) * self.scale
        if self.scale > self.position_limit:
            u = min(max(u, -self.position_limit), self.position_limit)
        if self.kind == "ideal":
            return u, u, 0.0, False
        target = u if self.lag <= 0 else d0 + self.alpha * (u - d0)
        want = target - d0
        lim = self.rate_limit * self.dt
        inc = min(max(want, -lim), lim)
        return d0 + inc, d0, inc, inc != want

    def small_signal(self) -> tuple[float, float, float, float, float, float]:
        """(S_δ, S_u, R_δ, R_u, A_δ, A_u) of the module docstring (no limit active)."""
        if self.kind == "ideal":
            return 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        al = self.alpha
        return 1.0, 0.0, -al, al, 1.0 - al, al

    def at_limit(self, delta: np.ndarray, rate: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Whether each deflection sits at the position limit or (limited actuator) its rate at
        the rate limit, to relative ``tol``."""
        lim = np.abs(delta) >= self.position_limit * (1 - tol)
        if self.kind == "limited":
            lim |= np.abs(rate) >= self.rate_limit * (1 - tol)
        return lim


def actuator_limits(config, model) -> tuple[float, float, object | None]:
    """(position limit rad, rate limit rad/s, activity scale or None) of a configuration:
    the paper's 12 deg and 1200 deg/s ('paper'), those × the wing's activity scale
    ('scaled', :func:`flutter_env.analysis.regulator.activity_scale` at the nominal Mach and the
    design margin), 'auto' (the default: the paper's own where both of the wing's ratios
    lie in [0.8, 1.25], as on ``newsom``, else scaled), or (deg, deg/s) given."""

    kind = config.limits_kind
    if isinstance(kind, tuple):
        return math.radians(kind[0]), math.radians(kind[1]), None
    if kind == "paper":
        return math.radians(published.POSITION_LIMIT_DEG), math.radians(published.RATE_LIMIT_DEG_S), None
    s = activity_scale(model, published.DESIGN_MARGIN, config.gust_scale)
    fd, fr = s.applied if kind == "auto" else (s.delta, s.rate)
    return math.radians(published.POSITION_LIMIT_DEG * fd), math.radians(published.RATE_LIMIT_DEG_S * fr), s


# -- the observation ------------------------------------------------------------------------


# -- the reward -----------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Reward:
    """``default``: r = 1 - min(1, (z_tip/z_div)² + ½(δ/δ_max)² + ½(δ̇/δ̇_max)²);
    ``lqr``: r = -(Xᵀ Q X + R δ²)/(R δ_max²).  -``penalty`` on the diverging step."""

    kind: str
    coef: tuple[float, float, float]  # 1/z_div², ½/δ_max², ½/δ̇_max²
    Q: np.ndarray
    R: float
    position_limit: float
    penalty: float

    def batch(self, x: np.ndarray, tip: np.ndarray, delta: np.ndarray, rate: np.ndarray) -> np.ndarray:
        if self.kind == "lqr":
            cost = np.einsum("ni,ij,nj->n", x, self.Q, x) + self.R * delta**2
            return -cost / (self.R * self.position_limit**2)
        c1, c2, c3 = self.coef
        return 1.0 - np.minimum(c1 * (tip * tip) + c2 * (delta * delta) + c3 * (rate * rate), 1.0)

    def scalar(self, x: np.ndarray, tip: float, delta: float, rate: float) -> float:
        if self.kind == "lqr":
            return float(self.batch(x[None, :], np.array([tip]), np.array([delta]), np.array([rate]))[0])
        c1, c2, c3 = self.coef
        return 1.0 - min(c1 * (tip * tip) + c2 * (delta * delta) + c3 * (rate * rate), 1.0)


def make_reward(config, actuator: Actuator, n_plant: int) -> Reward:
    Q = np.zeros((n_plant, n_plant)) if config.lqr_Q is None else np.asarray(config.lqr_Q, dtype=float)
    if Q.shape != (n_plant, n_plant):
        raise FlutterInputError(f"lqr_Q must be {n_plant} x {n_plant}, got {Q.shape}")
    coef = (1.0 / config.divergence_tip**2, 0.5 / actuator.position_limit**2, 0.5 / actuator.rate_limit**2)
    return Reward(config.reward, coef, Q, config.lqr_R, actuator.position_limit, config.divergence_penalty)


# -- one sampled flight condition -------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Condition:
    """One flight condition, sampled: the matrices of the module docstring and output rows."""

    mach: float
    qbar: float
    qbar_ratio: float
    velocity: float
    density: float
    Phi: np.ndarray
    Gamma: np.ndarray
    Gamma_r: np.ndarray
    Gamma_w: np.ndarray
    L: np.ndarray
    stationary: np.ndarray  # factor of the filter's stationary covariance, embedded in z
    C_w: np.ndarray  # w_g = C_w z (filtered gusts)
    open_loop_eigenvalues: np.ndarray
    key: tuple[float, float] = (0.0, 0.0)  # (mach, q) as configured (q: ratio or Pa)
    release: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # q̈₀ = release @ q₀
    static_gust: np.ndarray = field(default_factory=lambda: np.zeros(0))  # X* = static_gust w_g (A X* + H w_g = 0)
    gust_intensity: float = 1.0  # σ_w (m/s) the noise matrices L, stationary (and held white noise) carry
    noise_rank: int = 0  # non-zero columns of L (:func:`flutter_env.analysis.discrete.factor_rank`)

    @property
    def n_states(self) -> int:
        return self.Phi.shape[0]


@dataclass(frozen=True, eq=False)
class AugmentedPlant:
    """The continuous wing + gust filter at one condition, z = [X, x_f]:

        ż = A z + B δ + H_w w + G n,    w_g = C_w z

    (w: a white gust input, the ``white`` gust's held noise; n: unit white noise driving the
    forming filter x_f' = A_f x_f + B_f n, w_g = C_f x_f; no filter without a coloured gust)."""

    qbar: float  # Pa
    ss: Any  # flutter_env.aeroelastic.statespace.StateSpace of the wing at q̄
    A: np.ndarray
    B: np.ndarray
    H_w: np.ndarray
    G: np.ndarray | None  # None without a forming filter
    C_w: np.ndarray
    filter_states: int


def augmented_plant(model, config, mach: float, q: float) -> AugmentedPlant:
    """:class:`AugmentedPlant` of ``model`` at (Mach, q) (q a ratio to the open-loop flutter q̄,
    or Pa where the configuration fixes ``qbar``); the step ``config.dt`` is checked against
    the fastest root."""

    qf = model.flutter().qbar
    qbar = q if config.q_absolute else q * qf
    ss = model.state_space(qbar)
    check_step(np.linalg.eigvals(ss.A), config.dt, what=f"wing at Mach {mach:g}, q̄ = {qbar:.6g} Pa")
    N = ss.n_states
    spec = GustSpec(config.gust, ss.velocity, config.gust_intensity, config.gust_scale,
                    band=max(default_band(model.structure.natural_frequencies), 1.0))
    f = spec.filter() if config.gust in ("von_karman", "dryden") and config.gust_intensity > 0 else None
    if f is not None:
        Af, Bf, Cf, _ = f.state_space()
    else:
        Af, Bf, Cf = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    m = Af.shape[0]
    nz = N + m
    A = np.zeros((nz, nz))
    A[:N, :N] = ss.A
    A[:N, N:] = ss.H @ Cf
    A[N:, N:] = Af
    return AugmentedPlant(qbar=qbar, ss=ss, A=A, B=np.vstack([ss.B, np.zeros((m, 1))]),
                          H_w=np.vstack([ss.H, np.zeros((m, 1))]),
                          G=None if f is None else np.vstack([np.zeros((N, 1)), Bf]),
                          C_w=np.hstack([np.zeros((1, N)), Cf])[0], filter_states=m)


def sample_condition(model, config, mach: float, q: float, pad_to: int = 0) -> Condition:
    """The sampled plant + gust filter of ``model`` at (Mach, q) (q a ratio to the open-loop
    flutter q̄, or Pa where the configuration fixes ``qbar``), padded with inert states to
    ``pad_to`` so that every condition of a randomised environment shares one state size."""
    pl = augmented_plant(model, config, mach, q)
    ss, A, B, Hw = pl.ss, pl.A, pl.B, pl.H_w
    qf = model.flutter().qbar
    qbar = pl.qbar
    dt = config.dt
    N = ss.n_states
    nz = A.shape[0]
    Phi, Gam, Gw, Gr = ramp_hold(A, B, Hw, dt)
    if pl.G is not None:
        _, Qd = van_loan(A, pl.G, dt)
        L = psd_factor(Qd)
        S = np.zeros((nz, nz))
        S[N:, N:] = psd_factor(stationary_covariance(A[N:, N:], pl.G[N:]))
    else:
        L = np.zeros((nz, nz))
        S = np.zeros((nz, nz))
    Cw = pl.C_w
    if pad_to:
        if nz > pad_to:
            raise FlutterInputError(f"condition Mach {mach:g}, q {q:g} needs {nz} states, more than the {pad_to} "
                                    "sized from the ends of the randomisation ranges")
        pad = pad_to - nz

        def grow(M):
            return np.pad(M, [(0, pad if size == nz else 0) for size in M.shape])

        Phi, Gam, Gw, Gr, L, S, Cw = (grow(M) for M in (Phi, Gam, Gw, Gr, L, S, Cw))
    n = ss.n
    return Condition(mach=float(mach), qbar=qbar, qbar_ratio=qbar / qf, velocity=ss.velocity, density=ss.density,
                     Phi=Phi, Gamma=Gam[:, 0], Gamma_r=Gr[:, 0],
                     Gamma_w=Gw[:, 0] if config.gust == "white" else np.zeros_like(Gw[:, 0]), L=L, stationary=S,
                     C_w=Cw, open_loop_eigenvalues=np.linalg.eigvals(ss.A), key=(float(mach), float(q)),
                     release=-np.linalg.solve(ss.A[2 * n:, 2 * n:], ss.A[2 * n:, :n]),
                     static_gust=-np.linalg.solve(ss.A, ss.H[:, 0]), gust_intensity=float(config.gust_intensity),
                     noise_rank=factor_rank(L))


# -- a linear controller closed around the sampled wing -------------------------------------------


def loop_matrix(cond: Condition, actuator: Actuator, gx: np.ndarray, gd: float, gp: float, N: int,
                controller: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The small-signal sampled loop on [X, δ, δ_prev(, x_c)] (X: the first N states of the
    condition, gust filter included where N covers it) under the command

        u_k = g_x X_k + g_d δ_k + g_p δ_{k-1} (+ δ_max C_c x_c),
        x_c' = A_c x_c + B_c o_k                 (``controller`` = (A_c, B_c O, δ_max C_c))

    with the actuator's small-signal form (:meth:`Actuator.small_signal`):
    X' = Φ X + Γ (S_δ δ + S_u u) + Γ_r (R_δ δ + R_u u),  δ' = A_δ δ + A_u u,  δ_prev' = δ."""
    gx = np.concatenate([gx, np.zeros(N - gx.size)])
    Phi = cond.Phi[:N, :N]
    G = cond.Gamma[:N, None]
    Gr = cond.Gamma_r[:N, None]
    S_d, S_u, R_d, R_u, A_d, A_u = actuator.small_signal()
    Gu = G * S_u + Gr * R_u  # X' per unit command
    g = np.concatenate([gx, [gd, gp]])
    nc = 0 if controller is None else controller[0].shape[0]
    M = np.zeros((N + 2 + nc, N + 2 + nc))
    M[:N, :N] = Phi + Gu @ gx[None, :]
    M[:N, N] = (G * S_d + Gr * R_d + Gu * gd)[:, 0]
    M[:N, N + 1] = (Gu * gp)[:, 0]
    M[N, :N + 2] = A_u * g
    M[N, N] += A_d
    M[N + 1, N] = 1.0
    if nc:
        Ac, BcO, Cc = controller
        M[:N, N + 2:] = Gu @ Cc
        M[N, N + 2:] = A_u * Cc[0]
        M[N + 2:, :N + 2] = BcO
        M[N + 2:, N + 2:] = Ac
    return M
