"""The random draws of a core (part of :class:`flutter_env.envs.core.FlutterCore`): each copy's
generator and its blocks of noise (gust and, for the accelerometers, a generator of its own
seeded from the copy's without drawing from it), and the state a checkpoint keeps."""

from __future__ import annotations

import copy
import hashlib
import json

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.envs.copy_state import CopyState

#: normal draws a copy takes at once (one block a ``NOISE_BLOCK`` steps)
NOISE_BLOCK = 256


class Draws:
    """Per-copy generators, noise blocks and the core's checkpoint state."""

    def _refill(self, i: int) -> None:
        s = self.per_copy
        s.rngs[i].standard_normal(out=s.blocks[i])  # the draws of standard_normal((NOISE_BLOCK, k))
        if self._ns:
            s.srngs[i].standard_normal(out=s.sblocks[i])
        s.ptr[i] = 0

    def rng_states(self, i: int) -> tuple:
        """Copy ``i``'s generators' states (to undo a step's draws: next-step autoreset)."""
        r, sr = self.per_copy.rngs[i], self.per_copy.srngs[i]
        return (None if r is None else r.bit_generator.state, None if sr is None else sr.bit_generator.state)

    def restore_rng_states(self, i: int, states: tuple) -> None:
        for r, st in zip((self.per_copy.rngs[i], self.per_copy.srngs[i]), states):
            if r is not None and st is not None:
                r.bit_generator.state = st

    # -- state, for checkpoints ---------------------------------------------------------
    def get_state(self) -> dict:
        """Everything the next step depends on, as plain arrays and JSON-able values: the per-copy
        record's checkpoint fields (:class:`flutter_env.envs.copy_state.CopyState`; the actuator
        draws as ``actuator_draws``, the loop's gain and delay as ``loop``), the generators'
        states as numpy's dicts and the conditions by their (Mach, q) keys."""
        s = self.per_copy
        out = {k: getattr(s, k).copy() for k in CopyState.array_names(checkpoint=True)
               if k not in ("draws", "loop_gain", "loop_delay")}
        out.update({"srngs": [None if r is None else _rng_state(r) for r in s.srngs],
                    "rngs": [None if r is None else _rng_state(r) for r in s.rngs],
                    "conditions": [None if c is None else list(c.key) for c in s.cond],
                    "actuator_draws": s.draws.copy(), "loop": [s.loop_gain.tolist(), s.loop_delay.tolist()]})
        return out

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state` result (same configuration and number of copies)."""
        if len(state["conditions"]) != self.n:
            raise FlutterInputError(f"state holds {len(state['conditions'])} copies, this core {self.n}")
        s = self.per_copy
        for k in ("v", "delta", "delta_rate", "w_white", "steps", "ptr", "blocks"):
            getattr(s, k)[:] = state[k]
        if "meas_noise" in state:
            s.meas_noise[:] = state["meas_noise"]
            s.sblocks[:] = state["sblocks"]
            s.srngs = [None if r is None else _rng_from_state(r) for r in state["srngs"]]
        if "loop_buffer" in state and np.shape(state["loop_buffer"]) == s.loop_buffer.shape:
            s.loop_buffer[:] = state["loop_buffer"]
            s.loop_gain[:], s.loop_delay[:] = state["loop"][0], state["loop"][1]
        if self._dr:
            for i, d in enumerate(np.asarray(state["actuator_draws"], dtype=float)):
                self.set_actuator(i, *d)
        for i, (key, rs) in enumerate(zip(state["conditions"], state["rngs"])):
            s.rngs[i] = None if rs is None else _rng_from_state(rs)
            if key is not None:
                self.set_condition(i, self.condition(*key))
        self._sync = bool(np.all(s.ptr == s.ptr[0]))


def derived_rng(rng: np.random.Generator) -> np.random.Generator:
    """A generator seeded from ``rng``'s state (SHA-256 of it), without drawing from ``rng``."""
    digest = hashlib.sha256(json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode()).digest()
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int.from_bytes(digest, "little"))))


def _rng_state(rng: np.random.Generator) -> dict:
    return copy.deepcopy(rng.bit_generator.state)


def _rng_from_state(state: dict) -> np.random.Generator:
    bg = getattr(np.random, state["bit_generator"])()
    bg.state = state
    return np.random.Generator(bg)
