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
from flutter_env.analysis.discrete import factor_rank
from flutter_env.config import LOOP_DELAY_MAX, EnvConfig, env_config
from flutter_env.envs.build import build_parts
from flutter_env.envs.conditions import ConditionCache, release_state, transition_rows
from flutter_env.envs.copy_state import CopyState
from flutter_env.envs.draws import NOISE_BLOCK, derived_rng
from flutter_env.envs.dynamics import ACTION_MAX, Actuator, Condition, advance_actuator
from flutter_env.envs.observation import OBS_BOUND
from flutter_env.envs.products import Products
from flutter_env.envs.readout import Readout

__all__ = ["OBS_BOUND", "Condition", "FlutterCore"]


class FlutterCore:
    """Batched wing simulation (module docstring) of one :class:`flutter_env.config.EnvConfig`
    (``config``, or the environment's keyword arguments).  Its parts: the per-copy record
    ``per_copy`` (:class:`flutter_env.envs.copy_state.CopyState`), the models and sampled
    conditions ``conditions`` (:class:`flutter_env.envs.conditions.ConditionCache`), the
    step's product layout ``products`` and what it reports, ``readout``."""

    def __init__(self, n: int = 1, config: EnvConfig | None = None, *, per_copy_actuators: bool = False,
                 per_copy_loops: bool = False, **kwargs: Any):
        self.n = int(n)
        if self.n < 1:
            raise FlutterInputError(f"num_envs must be >= 1, got {n}")
        self.config = cfg = env_config(config, **kwargs)
        parts = build_parts(cfg)  # the one pass from the configuration to the parts
        self.wing, self.dt, self.gust, self.gust_intensity = cfg.wing, cfg.dt, cfg.gust, cfg.gust_intensity
        self.divergence_tip, self.max_steps = cfg.divergence_tip, cfg.max_steps
        self._limits = parts.rated_limits
        self.actuator, self.reward_fn, self.obs_map = parts.actuator, parts.reward_fn, parts.obs_map
        self.tip_row, self.n_modes, self.n_plant = parts.tip_row, parts.n_modes, parts.n_plant
        self.nz, self.nr = parts.nz, parts.nr  # every condition padded to nz states and nr noise directions
        self.conditions = ConditionCache(cfg.wing, parts.nz, parts.models, parts.activity_scale)
        self.products = Products()
        self._allocate(cfg, cfg.nominal_authority, per_copy_actuators, per_copy_loops)
        self.readout = Readout(self.obs_map, self.tip_row, self.n_plant, self.nz, self.gust == "white",
                               self.divergence_tip, self._ns, self._dr, self.actuator.kind == "limited")

    def _allocate(self, cfg: EnvConfig, au: float, per_copy_actuators: bool, per_copy_loops: bool) -> None:
        """The per-copy record (:class:`CopyState`, sized from ``nz``, ``nr`` and the observation)
        and the settings that decide which of its parts a step uses."""
        n, nz, nr = self.n, self.nz, self.nr
        self._nw = 1 if self.gust == "white" else 0  # one more normal a step for held white noise
        # one normal a sensor a step for the accelerometers' noise (sensors observation only)
        n_sens = self.obs_map.sensor_rows.shape[0]
        self._ns = n_sens if ((cfg.max_sensor_noise > 0 or per_copy_actuators)
                              and self.obs_map.mode == "sensors") else 0
        # domain randomisation: each copy's actuator and noise of its episode (drawn at reset)
        # per_copy_actuators: each copy's actuator and sensor noise set by the caller
        # (:meth:`reset_copies`; the evaluation engine's test conditions), the nominal kept for the laws
        self._dr = cfg.randomised_actuator or bool(per_copy_actuators)
        # a known loop perturbation between the law's command and the actuator (loop_gain,
        # loop_delay; each copy its own with per_copy_loops: the engine's empirical margins)
        gain, delay = cfg.nominal_loop  # drawn per episode where randomised (reset_one)
        self._perturbed = gain != 1.0 or delay > 0 or bool(per_copy_loops) or cfg.randomised_loop
        self.per_copy = CopyState.allocate(n, nz, nr, self._nw, self._ns, self.obs_map.dim,
                                           LOOP_DELAY_MAX + 1 if self._perturbed else 1, self.actuator,
                                           (au, cfg.nominal_lag, cfg.nominal_sensor_noise), (gain, delay),
                                           cfg.gust_intensity)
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
        c = self.condition(*self.config.draw(rng, options))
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
        self._sync = self.per_copy.in_step

    def _begin(self, i: int, rng: np.random.Generator, c: Condition) -> None:
        """:meth:`reset_one` after the draws of the condition and actuator: the stationary gust
        state, the release displacement, the first noise block."""
        s = self.per_copy
        s.rngs[i] = rng
        s.begin(i, release_state(c, rng, self.tip_row, self.n_plant, self.config.release_tip))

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
            a = self.per_copy.perturb(a)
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
        s.draw(v, self.nr, self._sync)
        ze = self.products.transition(v, s.WT, s.cond)
        z = ze[:, :nz]
        v[:, :nz] = z
        s.delta_rate = (d1 - d0) / self.dt
        s.delta = d1
        s.steps += 1
        if s.ptr[0] >= NOISE_BLOCK or not self._sync:
            for i in np.flatnonzero(s.ptr >= NOISE_BLOCK):
                s.refill(int(i))
            self._sync = s.in_step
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
            a = float(self.per_copy.perturb(np.array([a]))[0])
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
            s.refill(0)
        tip = float(ze[nz])
        diverged = not abs(tip) <= self.divergence_tip
        if diverged:
            reward = -self.reward_fn.penalty
        else:
            reward = self.reward_fn.scalar(z[:self.n_plant], tip, d1, rate)
        truncated = (not diverged) and steps >= self.max_steps
        return reward, diverged, truncated, clipped, pos_sat, rate_sat, tip

    # -- the models and conditions (:class:`ConditionCache`) --------------------------------
    def model(self, mach: float):
        """The shared aeroelastic model at ``mach``."""
        return self.conditions.model(mach)

    def activity_scale(self):
        return self.conditions.activity_scale(self.config)

    def condition(self, mach: float, q: float, gust_intensity: float | None = None) -> Condition:
        """The sampled condition at (Mach, q) (:meth:`ConditionCache.condition`)."""
        return self.conditions.condition(self.config, mach, q, gust_intensity)

    def redraw(self, **changes: Any) -> None:
        """Draw the conditions of later episodes from changed ``mach`` / ``qbar_ratio``
        distributions (a training curriculum); episodes under way keep theirs.  Every new
        corner must fit the state size and noise directions sized at construction."""
        bad = sorted(set(changes) - {"mach", "qbar_ratio"})
        if bad:
            raise FlutterInputError(f"redraw changes only mach and qbar_ratio, got {', '.join(bad)}")
        new = self.config.replace(**changes)
        for m, q in new.corner_conditions():
            c = self.condition(m, q)
            if factor_rank(c.L) > self.nr:
                raise FlutterInputError(f"redraw: Mach {m:g}, q {q:g} needs {factor_rank(c.L)} noise directions, "
                                        f"more than the {self.nr} sized at construction")
        self.config = new

    # -- per-copy settings and the copies kept --------------------------------------------------
    def set_actuator(self, i: int, authority: float, lag: float, noise: float) -> None:
        """Copy ``i``'s actuator for its episode: both limits × ``authority``, first-order
        ``lag`` (s), and the accelerometers' noise rms ``noise`` (m/s²)."""
        pos, rate = self._limits
        a = Actuator(self.config.actuator, pos * authority, rate * authority, lag, self.dt, command_scale=pos)
        self.per_copy.set_actuator(i, a, (authority, lag, noise))

    def set_condition(self, i: int, c: Condition) -> None:
        """Install the sampled matrices of condition ``c`` for copy ``i``."""
        self._install(np.array([i]), c)
        self._sync = self.per_copy.in_step

    def _install(self, idx: np.ndarray, c: Condition) -> None:
        if c.noise_rank > self.nr:
            raise FlutterInputError(f"the noise of Mach {c.mach:g}, q̄ ratio {c.qbar_ratio:.4g} needs "
                                    f"{c.noise_rank} directions, more than the {self.nr} sized at construction")
        self.per_copy.install(idx, c, transition_rows(c, self.nr, self.tip_row))
        self.products.stale = True

    def set_loops(self, gains: np.ndarray, delays: np.ndarray) -> None:
        """Each copy's loop perturbation (a core built with ``per_copy_loops``): the action times
        ``gains[i]``, ``delays[i]`` steps late."""
        if not self._perturbed:
            raise FlutterInputError("set_loops needs a core built with per_copy_loops=True")
        self.per_copy.set_loops(gains, delays)

    def select(self, keep: np.ndarray) -> None:
        """Keep only the copies ``keep`` (indices, in order): the others' episodes are dropped,
        the kept copies go on exactly as they would have (the evaluation engine drops the
        copies whose episodes have ended)."""
        self._replace_copies(self.per_copy.select(keep))

    def extend(self, other: FlutterCore) -> None:
        """Append the copies of ``other`` (a reset core of the same configuration) after this
        core's, each going on from its own state (the evaluation engine's follow-up cells join
        a running batch so)."""
        same = ("nz", "nr", "_nw", "_ns", "_dr", "_perturbed", "n_plant")
        if (any(getattr(self, k) != getattr(other, k) for k in same)
                or self.per_copy.loop_buffer.shape[1] != other.per_copy.loop_buffer.shape[1]):
            raise FlutterInputError("extend: the cores differ in their state, noise or per-copy settings")
        self._replace_copies(self.per_copy.extend(other.per_copy))

    def _replace_copies(self, record: CopyState) -> None:
        self.per_copy, self.n = record, record.n
        self.products.stale = True
        self._sync = record.in_step

    # -- checkpoints --------------------------------------------------------------------------
    def get_state(self) -> dict:
        """Everything the next step depends on, as plain arrays and JSON-able values
        (:meth:`CopyState.checkpoint`)."""
        return self.per_copy.checkpoint()

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state` result (same configuration and number of copies)."""
        if len(state["conditions"]) != self.n:
            raise FlutterInputError(f"state holds {len(state['conditions'])} copies, this core {self.n}")
        s = self.per_copy
        s.restore(state)
        if self._dr:
            for i, d in enumerate(np.asarray(state["actuator_draws"], dtype=float)):
                self.set_actuator(i, *d)
        for i, key in enumerate(state["conditions"]):
            if key is not None:
                self.set_condition(i, self.condition(*key))
        self._sync = s.in_step

    # -- what the core reports (:class:`Readout` of the per-copy record) ----------------------
    @property
    def obs_dim(self) -> int:
        return self.obs_map.dim

    def observation_layout(self) -> list[int | None]:
        """Position of each plant state in the observation (None where absent)."""
        return self.obs_map.layout()

    def observe(self) -> np.ndarray:
        return self.readout.observe(self.per_copy)

    def observe1(self) -> np.ndarray:
        return self.readout.observe1(self.per_copy)

    def info(self, i: int, flags: tuple | None = None, tip: float | None = None) -> dict:
        return self.readout.info(self.per_copy, i, flags, tip)

    def bytes_per_copy(self) -> int:
        """Bytes one copy holds in the per-copy arrays."""
        return self.per_copy.bytes_per_copy()
