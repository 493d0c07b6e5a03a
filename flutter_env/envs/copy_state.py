"""The per-copy state of a core as one record (:class:`CopyState`): row ``i`` of every array
and item ``i`` of every list belong to copy ``i``.

Everything that differs between a core's copies lives here and nowhere else, so keeping some
copies (:meth:`CopyState.select`), appending another core's (:meth:`CopyState.extend`) and the
memory a copy costs (:meth:`CopyState.bytes_per_copy`) follow from the fields; a house test
holds that a core keeps no other per-copy array.  What a checkpoint stores of it is
:meth:`flutter_env.envs.draws.Draws.get_state`: the fields marked ``checkpoint`` (the rest is
rebuilt from the stored conditions and actuator draws).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np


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

    def bytes_per_copy(self) -> int:
        """Bytes one copy holds in the arrays."""
        return int(sum(getattr(self, k).nbytes // max(self.n, 1) for k in self.array_names()))


__all__ = ["CopyState"]
