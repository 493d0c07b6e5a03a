"""The per-copy state of a core as one record (:class:`CopyState`): row ``i`` of every array
and item ``i`` of every list belong to copy ``i``.

Everything that differs between a core's copies lives here and nowhere else, so keeping some
copies (:meth:`CopyState.select`), appending another core's (:meth:`CopyState.extend`) and the
memory a copy costs (:meth:`CopyState.bytes_per_copy`) follow from the fields; a house test
holds that a core keeps no other per-copy array.  The per-copy operations of a core (noise
refills, installing a condition or an actuator, the loop perturbation, putting copies at rest)
are its methods.  What a checkpoint stores of it is :meth:`CopyState.checkpoint`: the fields
marked ``checkpoint`` (the rest is rebuilt from the stored conditions and actuator draws).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.config import LOOP_DELAY_MAX
from flutter_env.envs.draws import NOISE_BLOCK, rng_from_state, rng_state


def _array(checkpoint: bool = False):
    return field(metadata={"kind": "array", "checkpoint": checkpoint})


def _items():
    return field(metadata={"kind": "list"})


@dataclass(eq=False)
class CopyState:
    """The per-copy arrays and objects of a core (module docstring); shapes for n copies, nz
    sampled states, nr noise directions, nw = 1 for held white noise (else 0), ns noisy
    sensors, m observation entries, D = the loop's delay line."""

    # -- what the next step depends on (a checkpoint stores these) --------------------------
    #: (n, nz + 3 + nr) the step's input row [z | δ_start, δ_end − δ_start, w_white | ξ]
    v: np.ndarray = _array(True)
    #: (n,) surface deflection δ (rad) and its rate δ̇ (rad/s)
    delta: np.ndarray = _array(True)
    delta_rate: np.ndarray = _array(True)
    #: (n,) the held white-noise gust of the step (m/s; 0 for filtered gusts)
    w_white: np.ndarray = _array(True)
    #: (n,) steps taken in the episode
    steps: np.ndarray = _array(True)
    #: (n,) the next row of each copy's noise block; (n, NOISE_BLOCK, nr + nw) its gust
    #: normals, (n, NOISE_BLOCK, ns) its accelerometer normals, (n, m) the step's sensor noise
    ptr: np.ndarray = _array(True)
    blocks: np.ndarray = _array(True)
    sblocks: np.ndarray = _array(True)
    meas_noise: np.ndarray = _array(True)
    #: (n, 3) the episode's actuator draws (authority, lag s, sensor noise m/s²)
    draws: np.ndarray = _array(True)
    #: (n,) the loop perturbation's gain and delay (steps); (n, D) its delay line
    loop_gain: np.ndarray = _array(True)
    loop_delay: np.ndarray = _array(True)
    loop_buffer: np.ndarray = _array(True)
    # -- rebuilt from the condition and the actuator draws ----------------------------------
    #: (n, nz + 3 + nr, nz + 1) [Φ Γ Γ_r Γ_w L | tip row]ᵀ of the copy's condition
    WT: np.ndarray = _array()
    #: (n, nz) the gust's output row C_w; (n,) the condition's Mach, q̄ (Pa), q̄ ratio, σ_w (m/s)
    C_w: np.ndarray = _array()
    mach: np.ndarray = _array()
    qbar: np.ndarray = _array()
    qbar_ratio: np.ndarray = _array()
    gust_intensity: np.ndarray = _array()
    #: (n,) the copy's actuator: travel (rad), rate a step (rad), rate (rad/s), lag factor, lagged
    position_limit: np.ndarray = _array()
    rate_step: np.ndarray = _array()
    rate_limit: np.ndarray = _array()
    alpha: np.ndarray = _array()
    lagged: np.ndarray = _array()
    #: (n, 1) the accelerometers' noise rms (m/s²)
    sensor_noise: np.ndarray = _array()
    # -- per-copy objects --------------------------------------------------------------------
    #: the installed condition, the copy's generator, its sensors' generator, its actuator
    cond: list = _items()
    rngs: list = _items()
    srngs: list = _items()
    actuators: list = _items()

    @classmethod
    def allocate(cls, n: int, nz: int, nr: int, nw: int, ns: int, m: int, delay_line: int, actuator,
                 draws: tuple[float, float, float], loop: tuple[float, int], gust_intensity: float) -> CopyState:
        """The record of ``n`` copies at rest with the nominal ``actuator`` and its ``draws``
        (authority, lag s, sensor noise m/s²), the loop's (gain, delay) and σ_w (m/s); sizes as
        the class docstring's, ``delay_line`` the loop's D."""
        a = actuator
        return cls(
            v=np.zeros((n, nz + 3 + nr)), delta=np.zeros(n), delta_rate=np.zeros(n), w_white=np.zeros(n),
            steps=np.zeros(n, dtype=np.int64), ptr=np.zeros(n, dtype=np.int64),
            blocks=np.zeros((n, NOISE_BLOCK, nr + nw)), sblocks=np.zeros((n, NOISE_BLOCK, ns)),
            meas_noise=np.zeros((n, m)), draws=np.tile(draws, (n, 1)),
            loop_gain=np.full(n, loop[0]), loop_delay=np.full(n, loop[1], dtype=np.int64),
            loop_buffer=np.zeros((n, delay_line)), WT=np.zeros((n, nz + 3 + nr, nz + 1)), C_w=np.zeros((n, nz)),
            mach=np.zeros(n), qbar=np.zeros(n), qbar_ratio=np.zeros(n),
            gust_intensity=np.full(n, float(gust_intensity)),
            position_limit=np.full(n, a.position_limit), rate_step=np.full(n, a.rate_limit * a.dt),
            rate_limit=np.full(n, a.rate_limit), alpha=np.full(n, a.alpha), lagged=np.full(n, a.lag > 0),
            sensor_noise=np.full((n, 1), draws[2]), cond=[None] * n, rngs=[None] * n, srngs=[None] * n,
            actuators=[a] * n)

    @classmethod
    def array_names(cls, checkpoint: bool | None = None) -> tuple[str, ...]:
        """The array fields (those a checkpoint stores, or those it does not, where given)."""
        return tuple(f.name for f in fields(cls) if f.metadata["kind"] == "array"
                     and (checkpoint is None or f.metadata["checkpoint"] == checkpoint))

    @classmethod
    def list_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.metadata["kind"] == "list")

    @property
    def n(self) -> int:
        return len(self.cond)

    def select(self, keep: np.ndarray) -> CopyState:
        """The copies ``keep`` (indices, in that order)."""
        keep = np.asarray(keep, dtype=np.int64)
        arrays = {k: getattr(self, k)[keep] for k in self.array_names()}
        return CopyState(**arrays, **{k: [getattr(self, k)[int(i)] for i in keep] for k in self.list_names()})

    def extend(self, other: CopyState) -> CopyState:
        """These copies, then ``other``'s."""
        arrays = {k: np.concatenate([getattr(self, k), getattr(other, k)]) for k in self.array_names()}
        return CopyState(**arrays, **{k: list(getattr(self, k)) + list(getattr(other, k)) for k in self.list_names()})

    @property
    def in_step(self) -> bool:
        """Whether every copy reads the same row of its noise block (one index a step)."""
        return bool(self.n == 0 or np.all(self.ptr == self.ptr[0]))

    # -- the operations on one copy or a set of copies ----------------------------------------
    def begin(self, i: int, z: np.ndarray) -> None:
        """Copy ``i``'s episode from state ``z`` (its generators set): deflection, rate, steps and
        the loop's delay line 0, the first sensor noise and noise block drawn."""
        self.v[i, :z.size] = z
        self.delta[i] = self.delta_rate[i] = self.w_white[i] = 0.0
        self.steps[i] = 0
        self.loop_buffer[i] = 0.0
        ns = self.sblocks.shape[2]
        if ns:
            self.meas_noise[i, :ns] = self.sensor_noise[i, 0] * self.srngs[i].standard_normal(ns)
        self.refill(i)

    def draw(self, v: np.ndarray, nr: int, in_step: bool) -> None:
        """This step's noise of every copy into its input columns of ``v`` (gust, held white
        noise; ``nr`` noise directions) and the accelerometers' noise; ``in_step``: every copy
        at the same row of its block."""
        nz = v.shape[1] - 3 - nr
        p = int(self.ptr[0])
        xi = self.blocks[:, p] if in_step else self.blocks[np.arange(self.n), self.ptr]
        self.ptr += 1
        if self.blocks.shape[2] > nr:
            w_white = self.gust_intensity * xi[:, nr]
            v[:, nz + 2] = w_white
            self.w_white = w_white
        ns = self.sblocks.shape[2]
        if ns:
            self.meas_noise[:, :ns] = self.sensor_noise * (
                self.sblocks[:, p] if in_step else self.sblocks[np.arange(self.n), self.ptr - 1])
        v[:, nz + 3:] = xi[:, :nr]

    def refill(self, i: int) -> None:
        """Copy ``i``'s next noise block (and its accelerometers', where it has any)."""
        self.rngs[i].standard_normal(out=self.blocks[i])  # the draws of standard_normal((NOISE_BLOCK, k))
        if self.sblocks.shape[2]:
            self.srngs[i].standard_normal(out=self.sblocks[i])
        self.ptr[i] = 0

    def rng_states(self, i: int) -> tuple:
        """Copy ``i``'s generators' states (to undo a step's draws: next-step autoreset)."""
        r, sr = self.rngs[i], self.srngs[i]
        return (None if r is None else r.bit_generator.state, None if sr is None else sr.bit_generator.state)

    def restore_rng_states(self, i: int, states: tuple) -> None:
        for r, st in zip((self.rngs[i], self.srngs[i]), states):
            if r is not None and st is not None:
                r.bit_generator.state = st

    def set_actuator(self, i: int, actuator, draws: tuple[float, float, float]) -> None:
        """Copy ``i``'s actuator (:class:`flutter_env.envs.dynamics.Actuator`) and its draws
        (authority, lag s, sensor noise m/s²) for its episode."""
        self.actuators[i] = actuator
        self.draws[i] = draws
        self.position_limit[i], self.rate_limit[i], self.alpha[i] = (actuator.position_limit, actuator.rate_limit,
                                                                      actuator.alpha)
        self.rate_step[i] = actuator.rate_limit * actuator.dt
        self.lagged[i] = actuator.lag > 0
        self.sensor_noise[i, 0] = draws[2]

    def install(self, idx: np.ndarray, c, WT: np.ndarray) -> None:
        """Condition ``c`` (:class:`flutter_env.envs.dynamics.Condition`) and its transition
        ``WT`` into the copies ``idx``."""
        self.mach[idx], self.qbar[idx], self.qbar_ratio[idx] = c.mach, c.qbar, c.qbar_ratio
        self.gust_intensity[idx] = c.gust_intensity
        for i in idx:
            self.cond[int(i)] = c
        self.WT[idx] = WT
        self.C_w[idx] = c.C_w

    def rest(self, rows: np.ndarray) -> None:
        """Put the copies ``rows`` at rest: state, deflection, rate and the loop's delay line 0."""
        for k in ("v", "delta", "delta_rate", "w_white", "loop_buffer"):
            getattr(self, k)[rows] = 0.0

    def set_loops(self, gains: np.ndarray, delays: np.ndarray) -> None:
        """Each copy's loop perturbation: the action times ``gains[i]``, ``delays[i]`` steps late."""
        g = np.asarray(gains, dtype=float).reshape(self.n)
        d = np.asarray(delays).reshape(self.n)
        if np.any(~(g > 0)) or np.any(d < 0) or np.any(d > LOOP_DELAY_MAX) or np.any(d != np.round(d)):
            raise FlutterInputError(f"loop gains must be > 0 and delays integers in [0, {LOOP_DELAY_MAX}] steps")
        self.loop_gain[:] = g
        self.loop_delay[:] = d.astype(np.int64)

    def perturb(self, a: np.ndarray) -> np.ndarray:
        """a_k → gain × a_(k - delay), each copy's own (an action before its episode: 0)."""
        m = self.loop_buffer.shape[1]
        rows = np.arange(self.n)
        self.loop_buffer[rows, self.steps % m] = a * self.loop_gain
        return self.loop_buffer[rows, (self.steps - self.loop_delay) % m]

    # -- checkpoints ---------------------------------------------------------------------------
    def checkpoint(self) -> dict:
        """The checkpoint fields as plain arrays and JSON-able values (the actuator draws as
        ``actuator_draws``, the loop's gain and delay as ``loop``), the generators' states as
        numpy's dicts and the conditions by their (Mach, q) keys."""
        out = {k: getattr(self, k).copy() for k in self.array_names(checkpoint=True)
               if k not in ("draws", "loop_gain", "loop_delay")}
        out.update({"srngs": [None if r is None else rng_state(r) for r in self.srngs],
                    "rngs": [None if r is None else rng_state(r) for r in self.rngs],
                    "conditions": [None if c is None else list(c.key) for c in self.cond],
                    "actuator_draws": self.draws.copy(), "loop": [self.loop_gain.tolist(), self.loop_delay.tolist()]})
        return out

    def restore(self, state: dict) -> None:
        """The arrays and generators of a :meth:`checkpoint` (the conditions and actuators are
        the core's to reinstall)."""
        for k in ("v", "delta", "delta_rate", "w_white", "steps", "ptr", "blocks"):
            getattr(self, k)[:] = state[k]
        if "meas_noise" in state:
            self.meas_noise[:] = state["meas_noise"]
            self.sblocks[:] = state["sblocks"]
            self.srngs = [None if r is None else rng_from_state(r) for r in state["srngs"]]
        if "loop_buffer" in state and np.shape(state["loop_buffer"]) == self.loop_buffer.shape:
            self.loop_buffer[:] = state["loop_buffer"]
            self.loop_gain[:], self.loop_delay[:] = state["loop"][0], state["loop"][1]
        self.rngs = [None if rs is None else rng_from_state(rs) for rs in state["rngs"]]

    def bytes_per_copy(self) -> int:
        """Bytes one copy holds in the arrays."""
        return int(sum(getattr(self, k).nbytes // max(self.n, 1) for k in self.array_names()))


__all__ = ["CopyState"]
