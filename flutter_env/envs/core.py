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

from typing import Any

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.config import LOOP_DELAY_MAX, EnvConfig, env_config
from flutter_env.envs.build import build_parts
from flutter_env.envs.conditions import Conditions
from flutter_env.envs.copies import Copies
from flutter_env.envs.copy_state import CopyState
from flutter_env.envs.draws import NOISE_BLOCK, Draws, derived_rng
from flutter_env.envs.dynamics import ACTION_MAX, Condition, advance_actuator
from flutter_env.envs.observation import OBS_BOUND
from flutter_env.envs.readout import Readout

__all__ = ["OBS_BOUND", "Condition", "FlutterCore"]


class FlutterCore(Conditions, Draws, Readout, Copies):
    """Batched wing simulation (module docstring) of one :class:`flutter_env.config.EnvConfig`
    (``config``, or the environment's keyword arguments)."""

    def __init__(self, n: int = 1, config: EnvConfig | None = None, *, per_copy_actuators: bool = False,
                 per_copy_loops: bool = False, **kwargs: Any):
        self.n = int(n)
        if self.n < 1:
            raise FlutterInputError(f"num_envs must be >= 1, got {n}")
        self.config = cfg = env_config(config, **kwargs)
        parts = build_parts(cfg)  # the one pass from the configuration to the parts
        self.wing, self.dt, self.gust, self.gust_intensity = cfg.wing, cfg.dt, cfg.gust, cfg.gust_intensity
        self.divergence_tip, self.max_steps = cfg.divergence_tip, cfg.max_steps
        self._models: dict[float, Any] = dict(parts.models)
        self._conditions: dict[tuple[float, float], Condition] = {}  # padded to nz, built as met
        self._limits, self._scale = parts.rated_limits, parts.activity_scale
        self.actuator, self.reward_fn, self.obs_map = parts.actuator, parts.reward_fn, parts.obs_map
        self.tip_row, self.n_modes, self.n_plant = parts.tip_row, parts.n_modes, parts.n_plant
        self.nz, self.nr = parts.nz, parts.nr  # every condition padded to nz states and nr noise directions
        self._allocate(cfg, cfg.nominal_authority, per_copy_actuators, per_copy_loops)

    def _allocate(self, cfg: EnvConfig, au: float, per_copy_actuators: bool, per_copy_loops: bool) -> None:
        """The per-copy record (:class:`CopyState`, sized from ``nz``, ``nr`` and the observation)
        and the settings that decide which of its parts a step uses."""
        n, nz, nr = self.n, self.nz, self.nr
        self._nw = 1 if self.gust == "white" else 0  # one more normal a step for held white noise
        # one normal a sensor a step for the accelerometers' noise (sensors observation only)
        n_sens = self.obs_map.sensor_rows.shape[0]
        self._ns = n_sens if ((cfg.max_sensor_noise > 0 or per_copy_actuators)
                              and self.obs_map.mode == "sensors") else 0
        self.sensor_noise = cfg.nominal_sensor_noise
        # domain randomisation: each copy's actuator and noise of its episode (drawn at reset)
        # per_copy_actuators: each copy's actuator and sensor noise set by the caller
        # (:meth:`reset_copies`; the evaluation engine's test conditions), the nominal kept for the laws
        self._dr = cfg.randomised_actuator or bool(per_copy_actuators)
        # a known loop perturbation between the law's command and the actuator (loop_gain,
        # loop_delay; each copy its own with per_copy_loops: the engine's empirical margins)
        gain, delay = cfg.nominal_loop  # drawn per episode where randomised (reset_one)
        self._perturbed = gain != 1.0 or delay > 0 or bool(per_copy_loops) or cfg.randomised_loop
        act = self.actuator
        # the sensors' noise comes from a generator of its own, seeded from the copy's
        # generator's state at reset without drawing from it: the gust records are the same
        # with and without sensor noise (common random numbers)
        self.per_copy = CopyState(
            v=np.zeros((n, nz + 3 + nr)), delta=np.zeros(n), delta_rate=np.zeros(n), w_white=np.zeros(n),
            steps=np.zeros(n, dtype=np.int64), ptr=np.zeros(n, dtype=np.int64),
            blocks=np.zeros((n, NOISE_BLOCK, nr + self._nw)), sblocks=np.zeros((n, NOISE_BLOCK, self._ns)),
            meas_noise=np.zeros((n, self.obs_map.dim)),
            draws=np.tile([au, cfg.nominal_lag, cfg.nominal_sensor_noise], (n, 1)),
            loop_gain=np.full(n, gain), loop_delay=np.full(n, delay, dtype=np.int64),
            loop_buffer=np.zeros((n, LOOP_DELAY_MAX + 1 if self._perturbed else 1)),
            WT=np.zeros((n, nz + 3 + nr, nz + 1)), C_w=np.zeros((n, nz)), mach=np.zeros(n), qbar=np.zeros(n),
            qbar_ratio=np.zeros(n), gust_intensity=np.full(n, float(cfg.gust_intensity)),
            position_limit=np.full(n, act.position_limit), rate_step=np.full(n, act.rate_limit * cfg.dt),
            rate_limit=np.full(n, act.rate_limit), alpha=np.full(n, act.alpha), lagged=np.full(n, act.lag > 0),
            sensor_noise=np.full((n, 1), self.sensor_noise),
            cond=[None] * n, rngs=[None] * n, srngs=[None] * n, actuators=[act] * n)
        self._uniform = False
        self._groups: list[tuple[int, int, int]] | None = None
        self._layout_dirty = True
        self._sync = True

    # -- the per-copy record's entries other layers read ---------------------------------
    @property
    def delta(self) -> np.ndarray:
        """Each copy's surface deflection δ (rad)."""
        return self.per_copy.delta

    @property
    def delta_rate(self) -> np.ndarray:
        """Each copy's deflection rate δ̇ (rad/s)."""
        return self.per_copy.delta_rate

    @property
    def steps(self) -> np.ndarray:
        """Steps each copy has taken in its episode."""
        return self.per_copy.steps

    @property
    def cond(self) -> list:
        """Each copy's installed condition."""
        return self.per_copy.cond

    @property
    def z(self) -> np.ndarray:
        """The sampled state [X, x_f] of every copy (a view)."""
        return self.per_copy.v[:, :self.nz]

    @property
    def position_limit(self) -> float:
        """The nominal actuator's travel limit (rad)."""
        return self.actuator.position_limit

    @property
    def command_scale(self) -> float:
        """The deflection (rad) an action of 1 commands (the rated travel; equal to the
        position limit unless ``authority`` differs from 1)."""
        return self.actuator.scale

    @property
    def rate_limit(self) -> float:
        return self.actuator.rate_limit

    @property
    def observation(self) -> str:
        return self.obs_map.mode

    # -- reset and step ---------------------------------------------------------------
    def reset_one(self, i: int, rng: np.random.Generator, options: dict | None = None) -> None:
        """Start copy ``i``'s episode: draws, in this order, the condition (where randomised),
        the stationary gust state, the release displacement, then the first noise block."""
        if self._ns:
            self.per_copy.srngs[i] = derived_rng(rng)
        c = self._draw_condition(rng, options)
        if self._dr:
            self.set_actuator(i, *self.config.draw_actuator(rng))
        if self.config.randomised_loop:
            self.per_copy.loop_gain[i], self.per_copy.loop_delay[i] = self.config.draw_loop(rng)
        self._begin(i, rng, c)
        self.set_condition(i, c)

    def reset_copies(self, rngs: list[np.random.Generator], conditions: list[Condition],
                     actuators: np.ndarray | None = None) -> None:
        """Start every copy's episode at a given condition (no condition is drawn): copy i from
        generator ``rngs[i]`` at ``conditions[i]``, with (authority, lag s, sensor noise m/s²)
        ``actuators[i]`` where given (a core built with ``per_copy_actuators``).  The draws of
        each copy are :meth:`reset_one`'s for a configuration fixed at that condition, so a copy
        is the single environment built at it; the matrices are installed once per condition."""
        if len(rngs) != self.n or len(conditions) != self.n:
            raise FlutterInputError(f"reset_copies needs {self.n} generators and conditions, got {len(rngs)} and "
                                    f"{len(conditions)}")
        if actuators is not None and not self._dr:
            raise FlutterInputError("reset_copies: per-copy actuators need a core built with per_copy_actuators=True")
        for i, (rng, c) in enumerate(zip(rngs, conditions)):
            if self._ns:
                self.per_copy.srngs[i] = derived_rng(rng)
            if actuators is not None:
                self.set_actuator(i, *actuators[i])
            self._begin(i, rng, c)
        by: dict[int, list[int]] = {}
        for i, c in enumerate(conditions):
            by.setdefault(id(c), []).append(i)
        for idx in by.values():
            self._install(np.asarray(idx), conditions[idx[0]])
        self._sync = bool(np.all(self.per_copy.ptr == self.per_copy.ptr[0]))

    def _begin(self, i: int, rng: np.random.Generator, c: Condition) -> None:
        """:meth:`reset_one` after the draws of the condition and actuator: the stationary gust
        state, the release displacement, the first noise block."""
        s = self.per_copy
        s.rngs[i] = rng
        N = self.n_plant
        n_modes = self.n_modes
        z = c.stationary @ rng.standard_normal(self.nz)
        # initial modal displacement: random, scaled so that the modes' tip contributions
        # have root-sum-square initial_tip (no mode contributes more than initial_tip)
        # released at rest: q̇ = 0 and [q̈, lags] = -A_22⁻¹ A_20 q, so that their rates are 0 (no jerk from an
        # aerodynamic lag state out of step with the deflection)
        tip0 = self.config.release_tip
        q0 = rng.standard_normal(n_modes)
        rss = float(np.sqrt(np.sum((self.tip_row * q0) ** 2)))
        q0 = q0 * (tip0 / rss) if rss > 1e-12 and tip0 else np.zeros(n_modes)
        # the wing in static equilibrium under the first gust sample (A X* + H w_g = 0): the
        # gust field is stationary and mostly slow, so the wing starts in its quasi-static
        # response instead of meeting a sharp-edged gust of the first sample's size
        if c.C_w.any():
            z[:N] = c.static_gust * float(c.C_w @ z)
        z[:n_modes] += q0
        z[2 * n_modes:N] += c.release @ q0
        s.v[i, :self.nz] = z
        s.delta[i] = 0.0
        s.delta_rate[i] = 0.0
        s.w_white[i] = 0.0
        s.steps[i] = 0
        s.loop_buffer[i] = 0.0
        if self._ns:
            s.meas_noise[i, :self._ns] = s.sensor_noise[i, 0] * s.srngs[i].standard_normal(self._ns)
        self._refill(i)

    def step(self, actions: np.ndarray) -> dict:
        """The one transition: advance every copy one step with actions in [-1, 1] (shape
        (n,)); returns the per-copy arrays the environments turn into observations, rewards
        and flags.  (Written for speed: one matrix product a step, few numpy calls.)"""
        a = np.asarray(actions, dtype=float).reshape(self.n)
        if not np.abs(a).max() <= ACTION_MAX:  # NaN fails the comparison too
            i = int(np.flatnonzero(~(np.abs(a) <= ACTION_MAX))[0])
            where = f" (copy {i})" if self.n > 1 else ""
            raise FlutterInputError(f"action must be finite and within ±{ACTION_MAX:g} (valid range [-1, 1]; beyond "
                                    f"it clipped and counted), got {a[i]}{where}")
        clipped = np.abs(a) > 1.0
        if self._perturbed:
            a = self._perturb(a)
        s = self.per_copy
        d0 = s.delta
        nz = self.nz
        v = s.v
        if self._dr:
            d1, start, ramp, rate_sat = advance_actuator(self.config.actuator, d0, a, self._limits[0], s.position_limit,
                                                         s.rate_step, s.alpha, s.lagged)
            pos_sat = np.abs(d1) >= s.position_limit * (1 - 1e-12)
        else:
            d1, start, ramp, rate_sat = self.actuator.advance(d0, a)
            pos_sat = np.abs(d1) >= self.position_limit * (1 - 1e-12)
        v[:, nz] = start
        v[:, nz + 1] = ramp
        self._draw(v)
        ze = self._transition(v)
        z = ze[:, :nz]
        v[:, :nz] = z
        s.delta_rate = (d1 - d0) / self.dt
        s.delta = d1
        s.steps += 1
        if s.ptr[0] >= NOISE_BLOCK or not self._sync:
            for i in np.flatnonzero(s.ptr >= NOISE_BLOCK):
                self._refill(int(i))
            self._sync = bool(np.all(s.ptr == s.ptr[0]))
        tip = ze[:, nz]
        # NaN anywhere reaches q within a step; a NaN tip fails the comparison
        diverged = ~(np.abs(tip) <= self.divergence_tip)
        reward = self.reward_fn.batch(z[:, :self.n_plant], tip, s.delta, s.delta_rate)
        any_div = diverged.any()
        if any_div:
            reward = np.where(diverged, -self.reward_fn.penalty, reward)
        if int(s.steps.max()) >= self.max_steps:
            truncated = (s.steps >= self.max_steps) & ~diverged
        else:
            truncated = np.zeros(self.n, dtype=bool)
        return {"reward": reward, "terminated": diverged, "truncated": truncated, "tip": tip,
                "clipped": clipped, "position_saturated": pos_sat, "rate_saturated": rate_sat,
                "not_finite": ~np.isfinite(tip) if any_div else np.zeros(self.n, dtype=bool)}

    def _transition(self, v: np.ndarray) -> np.ndarray:
        """[z_{k+1}, tip_{k+1}] of every copy: ``v`` [z_k, s_k, r_k, w_k, ξ_k] times its
        condition's [Φ Γ Γ_r Γ_w L | tip row]ᵀ, by the fewest products the layout allows."""
        if self._layout_dirty:
            self._refresh_layout()
        WT = self.per_copy.WT
        if self._uniform:
            return v @ WT[0]
        if self._groups is None:
            return np.matmul(v[:, None, :], WT)[:, 0, :]
        k = self.nz + 1
        ze = np.empty((self.n, k))
        for a, b, r in self._groups:
            if b - a == r:
                np.matmul(v[a:b], WT[a], out=ze[a:b])
            else:  # (b - a) / r runs of r copies, each its own matrix
                np.matmul(v[a:b].reshape(-1, r, v.shape[1]), WT[a:b:r], out=ze[a:b].reshape(-1, r, k))
        return ze

    def _draw(self, v: np.ndarray) -> None:
        """This step's noise of every copy into its input columns of ``v`` (gust, held white
        noise) and the accelerometers' noise."""
        nz = self.nz
        s = self.per_copy
        p = int(s.ptr[0])
        xi = s.blocks[:, p] if self._sync else s.blocks[np.arange(self.n), s.ptr]
        s.ptr += 1
        if self._nw:
            w_white = s.gust_intensity * xi[:, self.nr]
            v[:, nz + 2] = w_white
            s.w_white = w_white
        if self._ns:
            s.meas_noise[:, :self._ns] = s.sensor_noise * (
                s.sblocks[:, p] if self._sync else s.sblocks[np.arange(self.n), s.ptr - 1])
        v[:, nz + 3:] = xi[:, :self.nr]

    def step1(self, action: float) -> tuple:
        """:meth:`step` for a single copy in Python floats (the single environment's fast path:
        the same objects and arithmetic, tested equal to :meth:`step` over every actuator ×
        reward × gust × observation): returns (reward, terminated, truncated, clipped,
        position_saturated, rate_saturated, tip)."""
        a = float(action)
        if not -ACTION_MAX <= a <= ACTION_MAX:  # NaN fails the comparison too
            raise FlutterInputError(f"action must be finite and within ±{ACTION_MAX:g} (valid range [-1, 1]; beyond "
                                    f"it clipped and counted), got {a}")
        clipped = a > 1.0 or a < -1.0
        if self._perturbed:
            a = float(self._perturb(np.array([a]))[0])
        s = self.per_copy
        d0 = float(s.delta[0])
        nz = self.nz
        v = s.v[0]
        act = s.actuators[0]
        d1, start, ramp, rate_sat = act.advance_scalar(d0, a)
        v[nz] = start
        v[nz + 1] = ramp
        pos_sat = abs(d1) >= act.position_limit * (1 - 1e-12)
        p = int(s.ptr[0])
        xi = s.blocks[0, p]
        s.ptr[0] = p + 1
        if self._nw:
            w = float(s.gust_intensity[0]) * float(xi[self.nr])
            v[nz + 2] = w
            s.w_white[0] = w
        if self._ns:
            s.meas_noise[0, :self._ns] = float(s.sensor_noise[0, 0]) * s.sblocks[0, p]
        v[nz + 3:] = xi[:self.nr]
        ze = v.dot(s.WT[0])  # the same BLAS product as @, without the matmul ufunc's cost
        z = ze[:nz]
        v[:nz] = z
        rate = (d1 - d0) / self.dt
        s.delta_rate[0] = rate
        s.delta[0] = d1
        steps = int(s.steps[0]) + 1
        s.steps[0] = steps
        if p + 1 >= NOISE_BLOCK:
            self._refill(0)
        tip = float(ze[nz])
        diverged = not abs(tip) <= self.divergence_tip
        if diverged:
            reward = -self.reward_fn.penalty
        else:
            reward = self.reward_fn.scalar(z[:self.n_plant], tip, d1, rate)
        truncated = (not diverged) and steps >= self.max_steps
        return reward, diverged, truncated, clipped, pos_sat, rate_sat, tip


