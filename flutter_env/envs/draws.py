"""The random draws of a core: the noise block each copy draws at once, the sensors' generator
seeded from a copy's without drawing from it, and generators to and from their plain states (a
checkpoint's)."""

from __future__ import annotations

import copy
import hashlib
import json

import numpy as np

#: normal draws a copy takes at once (one block a ``NOISE_BLOCK`` steps)
NOISE_BLOCK = 256


def derived_rng(rng: np.random.Generator) -> np.random.Generator:
    """A generator seeded from ``rng``'s state (SHA-256 of it), without drawing from ``rng``."""
    digest = hashlib.sha256(json.dumps(rng.bit_generator.state, sort_keys=True, default=str).encode()).digest()
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int.from_bytes(digest, "little"))))


def rng_state(rng: np.random.Generator) -> dict:
    """``rng``'s state as numpy's plain dict (a copy)."""
    return copy.deepcopy(rng.bit_generator.state)


def rng_from_state(state: dict) -> np.random.Generator:
    """The generator of a :func:`rng_state` dict."""
    bg = getattr(np.random, state["bit_generator"])()
    bg.state = state
    return np.random.Generator(bg)


__all__ = ["NOISE_BLOCK", "derived_rng", "rng_from_state", "rng_state"]
