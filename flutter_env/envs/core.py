"""The batched simulation core behind the single environment and its vector twins.

N copies of the wing are stepped with single numpy operations.  One copy's physics:

    plant (the paper's Eq. 12, states X = [q, q̇, q̈]):  Ẋ = A X + B δ + H w_g
    gust filter (von Kármán or Dryden):  ẋ_f = A_f x_f + B_f w,  w_g = C_f x_f,  w white (intensity π)
    z = [X, x_f]:  z_{k+1} = Φ z_k + Γ δ_k + Γ_r (δ_{k+1} - δ_k) + Γ_w w_k + L ξ_k,  ξ_k ~ N(0, I)

Φ, Γ, Γ_r from one matrix exponential of [[A, B, 0], [0, 0, 1/dt], [0, 0, 0]] dt: the
plant sees the deflection move linearly from δ_k to δ_{k+1} over the step (exact for the
rate-limited actuator's ramp, and for the ideal actuator δ_{k+1} = δ_k = command, the
zero-order hold).  L Lᵀ = Q_d is the exact discrete noise covariance (Van Loan).  White-noise
gusts are held over the step (w_k ~ N(0, σ²), band π/dt) and enter through Γ_w.

Randomness: copy i owns a numpy Generator; at reset it draws, in this order, the condition
(when randomised), the initial state, then a block of noise for the next steps; each
exhausted block is replaced by a fresh draw.  One copy of the core is therefore the single
environment, and N copies reproduce N single environments seeded alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import scipy.linalg

from flutter_env._validate import (
    FlutterInputError,
    check_choice,
    check_finite,
    check_mach,
    check_nonnegative,
    check_positive,
)
from flutter_env.discrete import check_step, factor_rank, psd_factor, stationary_covariance, van_loan
from flutter_env.gust import GUST_KINDS, VON_KARMAN_SCALE, GustSpec

OBSERVATIONS = ("full", "partial", "sensors")
ACTUATORS = ("ideal", "limited")
REWARDS = ("default", "lqr")
NOISE_BLOCK = 256
OBS_BOUND = 1e9
DEFAULT_SENSORS = ((0.25, 1.0), (0.75, 1.0), (0.25, 0.6), (0.75, 0.6))  # (chord fraction, span fraction)


@dataclass(frozen=True, eq=False)
class Condition:
    """One flight condition, sampled: matrices of the module docstring and output rows."""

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
    key: tuple[float, float] = (0.0, 0.0)  # (mach, q) as passed to FlutterCore.condition
    release: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # q̈₀ = release @ q₀
    static_gust: np.ndarray = field(default_factory=lambda: np.zeros(0))  # X* = static_gust w_g (A X* + H w_g = 0)


def _parse_choice(name: str, value: Any, check) -> tuple[str, Any]:
    """A fixed value, a (low, high) range (uniform) or a list (uniform choice)."""
    if isinstance(value, tuple):
        if len(value) != 2:
            raise FlutterInputError(f"{name} range must be (low, high), got {value!r}")
        lo, hi = check(value[0]), check(value[1])
        if not lo <= hi:
            raise FlutterInputError(f"{name} range needs low <= high, got {value!r}")
        return "range", (lo, hi)
    if isinstance(value, list):
        if not value:
            raise FlutterInputError(f"{name} list must not be empty")
        return "list", [check(v) for v in value]
    return "fixed", check(value)


class FlutterCore:
    """Batched wing simulation (module docstring).  Arguments as the environment's."""

    def __init__(self, n: int = 1, *, wing: Any = "newsom", mach: Any = 0.9, qbar_ratio: Any = 1.5,
                 qbar: float | None = None, gust: str = "von_karman", gust_intensity: float = 1.0,
                 gust_scale: float = VON_KARMAN_SCALE, dt: float = 0.002, actuator: str = "limited",
                 limits: str | tuple[float, float] | None = None, actuator_lag: float = 0.0,
                 observation: str = "partial", sensors: Sequence[tuple[float, float]] | None = None,
                 reward: str = "default", divergence_tip: float = 0.25, divergence_penalty: float = 100.0,
                 initial_tip: float | None = None, lqr_Q: np.ndarray | None = None, lqr_R: float = 1.0,
                 max_steps: int = 5000):
        from flutter_env.wings import get_wing

        self.n = int(n)
        if self.n < 1:
            raise FlutterInputError(f"num_envs must be >= 1, got {n}")
        self.wing = get_wing(wing) if isinstance(wing, str) else wing
        self.mach_mode, self.mach_spec = _parse_choice("mach", mach, check_mach)
        if qbar is not None:
            self.q_mode, self.q_spec, self.q_absolute = "fixed", check_positive("qbar", qbar, "Pa"), True
        else:
            self.q_mode, self.q_spec = _parse_choice("qbar_ratio", qbar_ratio,
                                                     lambda v: check_positive("qbar_ratio", v))
            self.q_absolute = False
        self.gust = check_choice("gust", gust, GUST_KINDS)
        self.sigma = check_nonnegative("gust_intensity", gust_intensity, "m/s")
        self.scale = check_positive("gust_scale", gust_scale, "m")
        self.dt = check_positive("dt", dt, "s")
        self.actuator = check_choice("actuator", actuator, ACTUATORS)
        self.lag = check_nonnegative("actuator_lag", actuator_lag, "s")
        self.observation = check_choice("observation", observation, OBSERVATIONS)
        self.reward_kind = check_choice("reward", reward, REWARDS)
        self.divergence_tip = check_positive("divergence_tip", divergence_tip, "m")
        self.divergence_penalty = check_finite("divergence_penalty", divergence_penalty)
        if initial_tip is None:  # the gust excites the wing from the first step; without one, a release
            initial_tip = 0.005 if (self.gust == "none" or self.sigma == 0) else 0.0
        self.initial_tip = check_nonnegative("initial_tip", initial_tip, "m")
        self.max_steps = int(max_steps)
        self._models: dict[float, Any] = {}
        self._conditions: dict[tuple[float, float], Condition] = {}
        self._scale = None
        if limits is None:  # the ideal actuator is the paper's linear model: its full travel
            limits = "paper" if actuator == "ideal" else "scaled"
        self.limits = limits
        self.position_limit, self.rate_limit = self._limits(limits)
        # default reward 1 - min(1, (tip/z_div)² + ½(δ/δ_max)² + ½(δ̇/δ̇_max)²), as coefficients
        self._reward_coef = (1.0 / self.divergence_tip**2, 0.5 / self.position_limit**2, 0.5 / self.rate_limit**2)
        self.sensor_points = tuple(sensors) if sensors is not None else DEFAULT_SENSORS
        self._outputs()
        N = self.model(self._nominal_mach()).structure.n * 3
        self.n_plant = N
        Q = np.zeros((N, N)) if lqr_Q is None else np.asarray(lqr_Q, dtype=float)
        if Q.shape != (N, N):
            raise FlutterInputError(f"lqr_Q must be {N} x {N}, got {Q.shape}")
        self.lqr_Q, self.lqr_R = Q, check_positive("lqr_R", lqr_R)
        # validate every condition the copies may meet (dt against the fastest root)
        self.nz = 0
        corners = [self.condition(m, q) for m, q in self._corner_conditions()]
        self.nz = max(c.Phi.shape[0] for c in corners)
        # noise directions: the exact Q_d has numerical rank ≈ 6 (of 25 states) in double precision
        self.nr = max(factor_rank(c.L) for c in corners)
        self._conditions.clear()  # rebuilt padded to nz
        nz = self.nz
        nr = self.nr
        self._v = np.zeros((self.n, nz + 3 + nr))  # [z | δ_start, δ_end - δ_start, w_white | ξ]
        # [Φ, Γ, Γ_r, Γ_w, L]ᵀ per copy, and one more column giving the new tip deflection
        self._WT = np.zeros((self.n, nz + 3 + nr, nz + 1))
        self.delta = np.zeros(self.n)
        self.delta_rate = np.zeros(self.n)
        self.w_white = np.zeros(self.n)
        self.steps = np.zeros(self.n, dtype=np.int64)
        self.cond: list[Condition | None] = [None] * self.n
        self.rngs: list[np.random.Generator | None] = [None] * self.n
        self._nw = 1 if self.gust == "white" else 0  # one more normal a step for held white noise
        self._blocks = np.zeros((self.n, NOISE_BLOCK, self.nr + self._nw))
        self._ptr = np.zeros(self.n, dtype=np.int64)
        self._Cw = np.zeros((self.n, self.nz))
        self._uniform = False
        self._sync = True

    @property
    def z(self) -> np.ndarray:
        """The sampled state [X, x_f] of every copy (a view)."""
        return self._v[:, :self.nz]

    # -- conditions -------------------------------------------------------------------
    def model(self, mach: float):
        if mach not in self._models:
            self._models[mach] = self.wing.model(mach)
        return self._models[mach]

    def _nominal_mach(self) -> float:
        return self.mach_spec if self.mach_mode == "fixed" else (
            self.mach_spec[0] if self.mach_mode == "list" else self.mach_spec[1])

    def _corner_conditions(self) -> list[tuple[float, float]]:
        machs = [self.mach_spec] if self.mach_mode == "fixed" else list(self.mach_spec)
        qs = [self.q_spec] if self.q_mode == "fixed" else list(self.q_spec)
        return [(m, q) for m in machs for q in qs]

    def _limits(self, limits) -> tuple[float, float]:
        from flutter_env import paper

        if isinstance(limits, (tuple, list)):
            if len(limits) != 2:
                raise FlutterInputError(f"limits must be 'scaled', 'paper' or (deg, deg/s), got {limits!r}")
            return (math.radians(check_positive("position limit", limits[0], "deg")),
                    math.radians(check_positive("rate limit", limits[1], "deg/s")))
        if limits == "paper":
            return math.radians(paper.POSITION_LIMIT_DEG), math.radians(paper.RATE_LIMIT_DEG_S)
        if limits == "scaled":
            s = self.activity_scale()
            return (math.radians(paper.POSITION_LIMIT_DEG * s.delta), math.radians(paper.RATE_LIMIT_DEG_S * s.rate))
        raise FlutterInputError(f"limits must be 'scaled', 'paper' or (deg, deg/s), got {limits!r}")

    def activity_scale(self):
        """The wing's partial-state LQR activity relative to the paper's, at the nominal
        Mach number and the design point 1.5 × q̄_F (:func:`flutter_env.lqr.activity_scale`)."""
        if self._scale is None:
            from flutter_env.lqr import activity_scale

            self._scale = activity_scale(self.model(self._nominal_mach()), 1.5, self.scale)
        return self._scale

    def _outputs(self) -> None:
        w = self.wing
        mo = w.modal_outputs() if hasattr(w, "modal_outputs") else {}
        if "tip_deflection" not in mo:
            raise FlutterInputError(f"wing {w.name!r} defines no tip deflection; the environment needs one")
        self.tip_row = np.asarray(mo["tip_deflection"], dtype=float)
        if self.observation == "sensors":
            pf = w.planform
            pts = []
            for cf, sf in self.sensor_points:
                y = check_finite("sensor span fraction", sf) * pf.semispan
                pts.append((float(pf.x_at(np.array([y]), cf)[0]), y))
            z, _ = w.modes.evaluate(np.array([p[0] for p in pts]), np.array([p[1] for p in pts]))
            self.sensor_rows = np.asarray(z).T  # (n_sensors, n_modes)
        else:
            self.sensor_rows = np.zeros((0, self.tip_row.size))

    def condition(self, mach: float, q: float) -> Condition:
        key = (float(mach), float(q))
        if key in self._conditions:
            return self._conditions[key]
        model = self.model(mach)
        qf = model.flutter().qbar
        qbar = q if self.q_absolute else q * qf
        ss = model.state_space(qbar)
        check_step(np.linalg.eigvals(ss.A), self.dt, what=f"wing at Mach {mach:g}, q̄ = {qbar:.6g} Pa")
        N = ss.n_states
        spec = GustSpec(self.gust, ss.velocity, self.sigma, self.scale,
                        band=max(1.5 * float(model.structure.natural_frequencies.max()), 1.0))
        f = spec.filter() if self.gust in ("von_karman", "dryden") and self.sigma > 0 else None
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
        B = np.vstack([ss.B, np.zeros((m, 1))])
        Hw = np.vstack([ss.H, np.zeros((m, 1))])
        # [[A, B, Hw, 0], [0, 0, 0, 1/dt], 0, 0] dt: Γ, Γ_w (held) and Γ_r (ramp)
        blk = np.zeros((nz + 3, nz + 3))
        blk[:nz, :nz] = A
        blk[:nz, nz:nz + 1] = B
        blk[:nz, nz + 1:nz + 2] = Hw
        blk[nz, nz + 2] = 1.0 / self.dt
        E = scipy.linalg.expm(blk * self.dt)
        Phi, Gam, Gw, Gr = E[:nz, :nz], E[:nz, nz:nz + 1], E[:nz, nz + 1:nz + 2], E[:nz, nz + 2:nz + 3]
        if f is not None:
            G = np.vstack([np.zeros((N, 1)), Bf])
            _, Qd = van_loan(A, G, self.dt)
            L = psd_factor(Qd)
            Pf = stationary_covariance(Af, Bf)
            S = np.zeros((nz, nz))
            S[N:, N:] = psd_factor(Pf)
        else:
            L = np.zeros((nz, nz))
            S = np.zeros((nz, nz))
        Cw = np.hstack([np.zeros((1, N)), Cf])[0]
        if self.nz:  # pad with inert states so that every condition shares one state size
            if nz > self.nz:
                raise FlutterInputError(f"condition Mach {mach:g}, q {q:g} needs {nz} states, more than the {self.nz} "
                                        "sized from the ends of the randomisation ranges")
            pad = self.nz - nz

            def grow(M):
                return np.pad(M, [(0, pad if size == nz else 0) for size in M.shape])

            Phi, Gam, Gw, Gr, L, S, Cw = (grow(M) for M in (Phi, Gam, Gw, Gr, L, S, Cw))
        c = Condition(mach=float(mach), qbar=qbar, qbar_ratio=qbar / qf, velocity=ss.velocity, density=ss.density,
                      Phi=Phi, Gamma=Gam[:, 0], Gamma_r=Gr[:, 0],
                      Gamma_w=Gw[:, 0] if self.gust == "white" else np.zeros_like(Gw[:, 0]), L=L, stationary=S, C_w=Cw,
                      open_loop_eigenvalues=np.linalg.eigvals(ss.A), key=key,
                      release=-np.linalg.solve(ss.A[2 * ss.n:, 2 * ss.n:], ss.A[2 * ss.n:, :ss.n]),
                      static_gust=-np.linalg.solve(ss.A, ss.H[:, 0]))
        self._conditions[key] = c
        return c

    def _draw_condition(self, rng: np.random.Generator, options: dict | None) -> Condition:
        opts = options or {}
        if "mach" in opts:
            mach = check_mach(opts["mach"])
        elif self.mach_mode == "fixed":
            mach = self.mach_spec
        else:
            mach = float(rng.choice(self.mach_spec)) if self.mach_mode == "list" else float(
                rng.uniform(*self.mach_spec))
        if "qbar_ratio" in opts:
            if self.q_absolute:
                raise FlutterInputError("options['qbar_ratio'] needs the environment built with qbar_ratio, not qbar")
            q = check_positive("qbar_ratio", opts["qbar_ratio"])
        elif self.q_mode == "fixed":
            q = self.q_spec
        else:
            q = float(rng.choice(self.q_spec)) if self.q_mode == "list" else float(rng.uniform(*self.q_spec))
        return self.condition(mach, q)

    # -- reset and step ---------------------------------------------------------------
    def reset_one(self, i: int, rng: np.random.Generator, options: dict | None = None) -> None:
        c = self._draw_condition(rng, options)
        self.rngs[i] = rng
        N = self.n_plant
        n_modes = N // 3
        z = c.stationary @ rng.standard_normal(self.nz)
        # initial modal displacement: random, scaled so that the modes' tip contributions
        # have root-sum-square initial_tip (no mode contributes more than initial_tip)
        # released at rest: q̇ = 0 and q̈ = -A_22⁻¹ A_20 q, so that q⃛ = 0 (no jerk from an
        # aerodynamic lag state out of step with the deflection)
        q0 = rng.standard_normal(n_modes)
        rss = float(np.sqrt(np.sum((self.tip_row * q0) ** 2)))
        q0 = q0 * (self.initial_tip / rss) if rss > 1e-12 and self.initial_tip else np.zeros(n_modes)
        # the wing in static equilibrium under the first gust sample (A X* + H w_g = 0): the
        # gust field is stationary and mostly slow, so the wing starts in its quasi-static
        # response instead of meeting a sharp-edged gust of the first sample's size
        if c.C_w.any():
            z[:N] = c.static_gust * float(c.C_w @ z)
        z[:n_modes] += q0
        z[2 * n_modes:3 * n_modes] += c.release @ q0
        self._v[i, :self.nz] = z
        self.delta[i] = 0.0
        self.delta_rate[i] = 0.0
        self.w_white[i] = 0.0
        self.steps[i] = 0
        self._refill(i)
        self.set_condition(i, c)

    def set_condition(self, i: int, c: Condition) -> None:
        """Install the sampled matrices of condition ``c`` for copy ``i``."""
        if factor_rank(c.L) > self.nr:
            raise FlutterInputError(f"the noise of Mach {c.mach:g}, q̄ ratio {c.qbar_ratio:.4g} needs "
                                    f"{factor_rank(c.L)} directions, more than the {self.nr} sized at construction")
        self.cond[i] = c
        W = np.hstack([c.Phi, c.Gamma[:, None], c.Gamma_r[:, None], c.Gamma_w[:, None], c.L[:, :self.nr]])
        self._WT[i, :, :self.nz] = W.T
        self._WT[i, :, self.nz] = self.tip_row @ W[:self.n_plant // 3]
        self._Cw[i] = c.C_w
        self._uniform = all(cc is self.cond[0] for cc in self.cond)
        self._sync = bool(np.all(self._ptr == self._ptr[0]))

    def _refill(self, i: int) -> None:
        self._blocks[i] = self.rngs[i].standard_normal((NOISE_BLOCK, self.nr + self._nw))
        self._ptr[i] = 0

    def step(self, actions: np.ndarray) -> dict:
        """Advance every copy one step with actions in [-1, 1] (shape (n,)); returns the
        per-copy arrays the environments turn into observations, rewards and flags.
        (Written for speed: one matrix product a step, few numpy calls.)"""
        a = np.asarray(actions, dtype=float).reshape(self.n)
        if not np.isfinite(a.sum()):
            bad = a[~np.isfinite(a)][0]
            raise ValueError(f"action must be finite (valid range [-1, 1]), got {bad}")
        clipped = np.abs(a) > 1.0
        u = np.minimum(np.maximum(a, -1.0), 1.0) * self.position_limit
        d0 = self.delta
        nz = self.nz
        v = self._v
        if self.actuator == "ideal":
            d1 = u
            v[:, nz] = u
            v[:, nz + 1] = 0.0
            rate_sat = np.zeros(self.n, dtype=bool)
        else:
            target = u if self.lag <= 0 else d0 + (1.0 - math.exp(-self.dt / self.lag)) * (u - d0)
            want = target - d0
            lim = self.rate_limit * self.dt
            inc = np.minimum(np.maximum(want, -lim), lim)
            rate_sat = inc != want
            d1 = d0 + inc  # between δ_k and the (in-range) target: inside the position limit
            v[:, nz] = d0
            v[:, nz + 1] = inc
        pos_sat = np.abs(d1) >= self.position_limit * (1 - 1e-12)
        p = int(self._ptr[0])
        xi = self._blocks[:, p] if self._sync else self._blocks[np.arange(self.n), self._ptr]
        self._ptr += 1
        if self._nw:
            w_white = self.sigma * xi[:, -1]
            v[:, nz + 2] = w_white
            self.w_white = w_white
        v[:, nz + 3:] = xi[:, :self.nr]
        if self._uniform:
            ze = v @ self._WT[0]
        else:
            ze = np.matmul(v[:, None, :], self._WT)[:, 0, :]
        z = ze[:, :nz]
        v[:, :nz] = z
        self.delta_rate = (d1 - d0) / self.dt
        self.delta = d1
        self.steps += 1
        if self._ptr[0] >= NOISE_BLOCK or not self._sync:
            for i in np.flatnonzero(self._ptr >= NOISE_BLOCK):
                self._refill(int(i))
            self._sync = bool(np.all(self._ptr == self._ptr[0]))
        tip = ze[:, nz]
        # NaN anywhere reaches q within a step; a NaN tip fails the comparison
        diverged = ~(np.abs(tip) <= self.divergence_tip)
        reward = self._reward(z, tip)
        any_div = diverged.any()
        if any_div:
            reward = np.where(diverged, -self.divergence_penalty, reward)
        if int(self.steps.max()) >= self.max_steps:
            truncated = (self.steps >= self.max_steps) & ~diverged
        else:
            truncated = np.zeros(self.n, dtype=bool)
        return {"reward": reward, "terminated": diverged, "truncated": truncated, "tip": tip,
                "clipped": clipped, "position_saturated": pos_sat, "rate_saturated": rate_sat,
                "not_finite": ~np.isfinite(tip) if any_div else np.zeros(self.n, dtype=bool)}

    def step1(self, action: float) -> tuple:
        """:meth:`step` for a single copy in Python floats (the single environment's path,
        same arithmetic): returns (reward, terminated, truncated, clipped, position_saturated,
        rate_saturated, tip)."""
        a = float(action)
        if not math.isfinite(a):
            raise ValueError(f"action must be finite (valid range [-1, 1]), got {a}")
        clipped = a > 1.0 or a < -1.0
        dm = self.position_limit
        u = min(max(a, -1.0), 1.0) * dm
        d0 = float(self.delta[0])
        nz = self.nz
        v = self._v[0]
        if self.actuator == "ideal":
            d1 = u
            v[nz] = u
            v[nz + 1] = 0.0
            rate_sat = False
        else:
            target = u if self.lag <= 0 else d0 + (1.0 - math.exp(-self.dt / self.lag)) * (u - d0)
            want = target - d0
            lim = self.rate_limit * self.dt
            inc = min(max(want, -lim), lim)
            rate_sat = inc != want
            d1 = d0 + inc
            v[nz] = d0
            v[nz + 1] = inc
        pos_sat = abs(d1) >= dm * (1 - 1e-12)
        p = int(self._ptr[0])
        xi = self._blocks[0, p]
        self._ptr[0] = p + 1
        if self._nw:
            w = self.sigma * float(xi[-1])
            v[nz + 2] = w
            self.w_white[0] = w
        v[nz + 3:] = xi[:self.nr]
        ze = v @ self._WT[0]
        z = ze[:nz]
        v[:nz] = z
        rate = (d1 - d0) / self.dt
        self.delta_rate[0] = rate
        self.delta[0] = d1
        self.steps[0] += 1
        if p + 1 >= NOISE_BLOCK:
            self._refill(0)
        tip = float(ze[nz])
        diverged = not abs(tip) <= self.divergence_tip
        if diverged:
            reward = -self.divergence_penalty
        elif self.reward_kind == "lqr":
            reward = float(self._reward(z[None, :], np.array([tip]))[0])
        else:
            c1, c2, c3 = self._reward_coef
            reward = 1.0 - min(c1 * (tip * tip) + c2 * (d1 * d1) + c3 * (rate * rate), 1.0)
        truncated = (not diverged) and int(self.steps[0]) >= self.max_steps
        return reward, diverged, truncated, clipped, pos_sat, rate_sat, tip

    def _reward(self, z: np.ndarray, tip: np.ndarray) -> np.ndarray:
        if self.reward_kind == "lqr":
            x = z[:, :self.n_plant]
            cost = np.einsum("ni,ij,nj->n", x, self.lqr_Q, x) + self.lqr_R * self.delta**2
            return -cost / (self.lqr_R * self.position_limit**2)
        c1, c2, c3 = self._reward_coef
        return 1.0 - np.minimum(c1 * (tip * tip) + c2 * (self.delta * self.delta)
                                + c3 * (self.delta_rate * self.delta_rate), 1.0)

    # -- observations -----------------------------------------------------------------
    @property
    def obs_dim(self) -> int:
        n_modes = self.n_plant // 3
        return {"full": 3 * n_modes, "partial": 2 * n_modes, "sensors": self.sensor_rows.shape[0]}[self.observation] + 2

    def observation_layout(self) -> list[int | None]:
        """Position of each plant state in the observation (None where absent)."""
        n_modes = self.n_plant // 3
        if self.observation == "full":
            return list(range(3 * n_modes))
        if self.observation == "partial":
            return [None] * n_modes + list(range(2 * n_modes))
        return [None] * (3 * n_modes)

    def observe(self) -> np.ndarray:
        n_modes = self.n_plant // 3
        n = self.n
        if self.observation == "sensors":
            core = self.z[:, 2 * n_modes:3 * n_modes] @ self.sensor_rows.T
        else:
            core = self.z[:, (0 if self.observation == "full" else n_modes):3 * n_modes]
        k = core.shape[1]
        obs = np.empty((n, k + 2), dtype=np.float32)
        obs[:, :k] = core
        obs[:, k] = self.delta
        obs[:, k + 1] = self.delta_rate
        np.minimum(obs, OBS_BOUND, out=obs)
        np.maximum(obs, -OBS_BOUND, out=obs)
        return obs

    def observe1(self) -> np.ndarray:
        """Observation of copy 0 as float32 (the single environment's path)."""
        n_modes = self.n_plant // 3
        z = self._v[0]
        if self.observation == "sensors":
            core = self.sensor_rows @ z[2 * n_modes:3 * n_modes]
        else:
            core = z[(0 if self.observation == "full" else n_modes):3 * n_modes]
        k = core.shape[0]
        obs = np.empty(k + 2, dtype=np.float32)
        obs[:k] = core
        obs[k] = self.delta[0]
        obs[k + 1] = self.delta_rate[0]
        if not -OBS_BOUND <= float(np.abs(obs).max()) <= OBS_BOUND:
            np.nan_to_num(obs, copy=False, nan=OBS_BOUND, posinf=OBS_BOUND, neginf=-OBS_BOUND)
            np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)
        return obs

    def gust_at(self, i: int) -> float:
        """w_g (m/s) of copy ``i``."""
        return float(self.w_white[i]) if self.gust == "white" else float(self._Cw[i] @ self._v[i, :self.nz])

    def info(self, i: int, flags: tuple | None = None) -> dict:
        """The info dict of copy ``i``; ``flags`` = (action clipped, position saturated, rate
        saturated, terminated) of the step just taken."""
        c = self.cond[i]
        tip = float(self._v[i, :self.n_plant // 3] @ self.tip_row)
        d = {"delta": float(self.delta[i]), "delta_rate": float(self.delta_rate[i]), "w_g": self.gust_at(i),
             "state": self._v[i, :self.n_plant].copy(), "tip_deflection": tip,
             "mach": c.mach, "qbar": c.qbar, "qbar_ratio": c.qbar_ratio}
        if flags is not None:
            clipped, pos_sat, rate_sat, terminated = flags
            d.update({"action_clipped": bool(clipped), "position_saturated": bool(pos_sat),
                      "rate_saturated": bool(rate_sat)})
            if terminated:
                d["divergence"] = ("state not finite" if not np.isfinite(tip) else
                                   f"|tip deflection| {abs(tip):.4g} m > {self.divergence_tip:g} m")
        return d

    def step_flags(self, out: dict, i: int) -> tuple:
        """:meth:`info`'s ``flags`` of copy ``i`` from a :meth:`step` result."""
        return (out["clipped"][i], out["position_saturated"][i], out["rate_saturated"][i], out["terminated"][i])
