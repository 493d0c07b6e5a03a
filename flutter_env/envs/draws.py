"""The random draws of a core (part of :class:`flutter_env.envs.core.FlutterCore`): each copy's
generator and its blocks of noise (gust and, for the accelerometers, a generator of its own
seeded from the copy's without drawing from it), and the state a checkpoint keeps."""

from __future__ import annotations

import copy
import hashlib
import json

import numpy as np

from flutter_env._validate import FlutterInputError

#: normal draws a copy takes at once (one block a ``NOISE_BLOCK`` steps)
NOISE_BLOCK = 256


class Draws:
    """Per-copy generators, noise blocks and the core's checkpoint state."""

    def _refill(self, i: int) -> None:
        self.rngs[i].standard_normal(out=self._blocks[i])  # the draws of standard_normal((NOISE_BLOCK, k))
        if self._ns:
            self.srngs[i].standard_normal(out=self._sblocks[i])
        self._ptr[i] = 0

    def rng_states(self, i: int) -> tuple:
        """Copy ``i``'s generators' states (to undo a step's draws: next-step autoreset)."""
        r, sr = self.rngs[i], self.srngs[i]
        return (None if r is None else r.bit_generator.state, None if sr is None else sr.bit_generator.state)

    def restore_rng_states(self, i: int, states: tuple) -> None:
        for r, st in zip((self.rngs[i], self.srngs[i]), states):
            if r is not None and st is not None:
                r.bit_generator.state = st

    # -- state, for checkpoints ---------------------------------------------------------
    def get_state(self) -> dict:
        """Everything the next step depends on, as plain arrays and JSON-able values (the
        generators' states as numpy's dicts; conditions by their (Mach, q) keys)."""
        return {"v": self._v.copy(), "delta": self.delta.copy(), "delta_rate": self.delta_rate.copy(),
                "w_white": self.w_white.copy(), "steps": self.steps.copy(), "ptr": self._ptr.copy(),
                "meas_noise": self.meas_noise.copy(), "sblocks": self._sblocks.copy(),
                "srngs": [None if r is None else _rng_state(r) for r in self.srngs],
                "blocks": self._blocks.copy(),
                "rngs": [None if r is None else _rng_state(r) for r in self.rngs],
                "conditions": [None if c is None else list(c.key) for c in self.cond],
                "actuator_draws": self.draws.copy(), "loop_buffer": self._abuf.copy(),
                "loop": [self._lgain.tolist(), self._ldelay.tolist()]}

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`get_state` result (same configuration and number of copies)."""
        if len(state["conditions"]) != self.n:
            raise FlutterInputError(f"state holds {len(state['conditions'])} copies, this core {self.n}")
        self._v[:] = state["v"]
        self.delta[:] = state["delta"]
        self.delta_rate[:] = state["delta_rate"]
        self.w_white[:] = state["w_white"]
        self.steps[:] = state["steps"]
        self._ptr[:] = state["ptr"]
        if "meas_noise" in state:
            self.meas_noise[:] = state["meas_noise"]
            self._sblocks[:] = state["sblocks"]
            self.srngs = [None if r is None else _rng_from_state(r) for r in state["srngs"]]
        self._blocks[:] = state["blocks"]
        if "loop_buffer" in state and np.shape(state["loop_buffer"]) == self._abuf.shape:
            self._abuf[:] = state["loop_buffer"]
            self._lgain[:], self._ldelay[:] = state["loop"][0], state["loop"][1]
        if self._dr:
            for i, d in enumerate(np.asarray(state["actuator_draws"], dtype=float)):
                self.set_actuator(i, *d)
        for i, (key, rs) in enumerate(zip(state["conditions"], state["rngs"])):
            self.rngs[i] = None if rs is None else _rng_from_state(rs)
            if key is not None:
                self.set_condition(i, self.condition(*key))
        self._sync = bool(np.all(self._ptr == self._ptr[0]))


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
