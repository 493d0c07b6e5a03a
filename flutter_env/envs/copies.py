"""Per-copy settings of a core (part of :class:`flutter_env.envs.core.FlutterCore`): each copy's
actuator and sensor noise (domain randomisation, the engine's test conditions), its sampled
condition, the known loop perturbation between command and actuator (gain, delay), and the
selection of the copies still running."""

from __future__ import annotations

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.config import LOOP_DELAY_MAX
from flutter_env.envs.dynamics import Actuator, Condition


class Copies:
    """The per-copy setters of the core's arrays."""

    def set_actuator(self, i: int, authority: float, lag: float, noise: float) -> None:
        """Copy ``i``'s actuator for its episode: both limits × ``authority``, first-order
        ``lag`` (s), and the accelerometers' noise rms ``noise`` (m/s²)."""
        s = self.per_copy
        pos, rate = self._limits
        a = Actuator(self.config.actuator, pos * authority, rate * authority, lag, self.dt, command_scale=pos)
        s.actuators[i] = a
        s.draws[i] = (authority, lag, noise)
        s.position_limit[i], s.rate_step[i], s.alpha[i] = a.position_limit, a.rate_limit * self.dt, a.alpha
        s.rate_limit[i] = a.rate_limit
        s.lagged[i] = a.lag > 0
        s.sensor_noise[i, 0] = noise

    def set_condition(self, i: int, c: Condition) -> None:
        """Install the sampled matrices of condition ``c`` for copy ``i``."""
        self._install(np.array([i]), c)
        self._sync = bool(np.all(self.per_copy.ptr == self.per_copy.ptr[0]))

    def _install(self, idx: np.ndarray, c: Condition) -> None:
        """Write condition ``c``'s transition into the copies ``idx``."""
        s = self.per_copy
        if c.noise_rank > self.nr:
            raise FlutterInputError(f"the noise of Mach {c.mach:g}, q̄ ratio {c.qbar_ratio:.4g} needs "
                                    f"{c.noise_rank} directions, more than the {self.nr} sized at construction")
        s.mach[idx], s.qbar[idx], s.qbar_ratio[idx] = c.mach, c.qbar, c.qbar_ratio
        s.gust_intensity[idx] = c.gust_intensity
        for i in idx:
            s.cond[int(i)] = c
        W = np.hstack([c.Phi, c.Gamma[:, None], c.Gamma_r[:, None], c.Gamma_w[:, None], c.L[:, :self.nr]])
        WT = np.empty((W.shape[1], self.nz + 1))
        WT[:, :self.nz] = W.T
        WT[:, self.nz] = self.tip_row @ W[:self.n_modes]
        s.WT[idx] = WT
        s.C_w[idx] = c.C_w
        self._layout_dirty = True

    def _refresh_layout(self) -> None:
        """Which product the step takes: one matrix for all copies (one condition); for few
        runs of copies that share a condition (the evaluation engine orders its copies so), one
        stacked product per stretch of consecutive runs of equal length (``_groups``: first row,
        end row, run length); else a batched product over copies."""
        ids = np.fromiter((id(c) for c in self.per_copy.cond), dtype=np.int64, count=self.n)
        starts = np.flatnonzero(np.diff(ids)) + 1
        self._uniform = starts.size == 0
        bounds = np.concatenate([[0], starts, [self.n]])
        self._groups = None
        if not self._uniform and bounds.size - 1 <= max(1, self.n // 8):
            self._groups = []
            for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
                g = self._groups
                if g and g[-1][2] == b - a and g[-1][1] == a:
                    g[-1] = (g[-1][0], b, b - a)
                else:
                    g.append((a, b, b - a))
        self._layout_dirty = False

    def run_order(self, keep: np.ndarray) -> np.ndarray:
        """``keep`` (rows) reordered so that runs of one condition of equal length lie side by
        side (each run's rows in their order): what :meth:`select` should keep for the step's
        fewest products."""
        keep = np.asarray(keep, dtype=np.int64)
        ids = np.fromiter((id(self.per_copy.cond[int(i)]) for i in keep), dtype=np.int64, count=keep.size)
        _, first, inv, size = np.unique(ids, return_index=True, return_inverse=True, return_counts=True)
        # runs by (length, first appearance); rows within a run keep their order (stable sort)
        order = np.lexsort((first[inv], size[inv]))
        return keep[order]

    def select(self, keep: np.ndarray) -> None:
        """Keep only the copies ``keep`` (indices, in order): the others' episodes are dropped,
        the kept copies go on exactly as they would have (the evaluation engine drops the
        copies whose episodes have ended)."""
        self.per_copy = self.per_copy.select(keep)
        self.n = self.per_copy.n
        self._layout_dirty = True
        self._sync = bool(self.n == 0 or np.all(self.per_copy.ptr == self.per_copy.ptr[0]))

    def extend(self, other) -> None:
        """Append the copies of ``other`` (a reset core of the same configuration) after this
        core's, each going on from its own state (the evaluation engine's follow-up cells join
        a running batch so)."""
        same = ("nz", "nr", "_nw", "_ns", "_dr", "_perturbed", "n_plant")
        if (any(getattr(self, k) != getattr(other, k) for k in same)
                or self.per_copy.loop_buffer.shape[1] != other.per_copy.loop_buffer.shape[1]):
            raise FlutterInputError("extend: the cores differ in their state, noise or per-copy settings")
        self.per_copy = self.per_copy.extend(other.per_copy)
        self.n += other.n
        self._layout_dirty = True
        self._sync = bool(np.all(self.per_copy.ptr == self.per_copy.ptr[0]))

    def rest(self, rows: np.ndarray) -> None:
        """Put the copies ``rows`` at rest (state, deflection, rate, the loop's delay line 0),
        their episodes having ended: the evaluation engine carries such copies until it next
        drops ended copies (:meth:`select`), and a diverged state would otherwise overflow."""
        s = self.per_copy
        s.v[rows] = 0.0
        s.delta[rows] = 0.0
        s.delta_rate[rows] = 0.0
        s.w_white[rows] = 0.0
        s.loop_buffer[rows] = 0.0

    def set_loops(self, gains: np.ndarray, delays: np.ndarray) -> None:
        """Each copy's loop perturbation (a core built with ``per_copy_loops``): the action times
        ``gains[i]``, ``delays[i]`` steps late."""
        s = self.per_copy
        if not self._perturbed:
            raise FlutterInputError("set_loops needs a core built with per_copy_loops=True")
        g = np.asarray(gains, dtype=float).reshape(self.n)
        d = np.asarray(delays).reshape(self.n)
        if np.any(~(g > 0)) or np.any(d < 0) or np.any(d > LOOP_DELAY_MAX) or np.any(d != np.round(d)):
            raise FlutterInputError(f"loop gains must be > 0 and delays integers in [0, {LOOP_DELAY_MAX}] steps")
        s.loop_gain[:] = g
        s.loop_delay[:] = d.astype(np.int64)

    def _perturb(self, a: np.ndarray) -> np.ndarray:
        """a_k → gain × a_(k - delay), each copy's own (an action before its episode: 0)."""
        s = self.per_copy
        m = s.loop_buffer.shape[1]
        rows = np.arange(self.n)
        s.loop_buffer[rows, s.steps % m] = a * s.loop_gain
        return s.loop_buffer[rows, (s.steps - s.loop_delay) % m]
