"""Per-episode draws of an environment argument: a fixed value, :class:`Uniform` or :class:`Choice`,
each value validated by its argument's check, and the helpers that read one (its corners,
nominal value, mean, a sample, its JSON form)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from flutter_env._validate import (
    FlutterInputError,
)


@dataclass(frozen=True)
class Uniform:
    """A value drawn uniformly from [low, high] at each reset (``rng.uniform(low, high)``)."""

    low: float
    high: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))

    @property
    def corners(self) -> tuple[float, ...]:
        return (self.low, self.high)

    @property
    def nominal(self) -> float:
        """The harsher end (the highest Mach or q̄ ratio): the one limits are sized at."""
        return self.high

    @property
    def mean(self) -> float:
        return 0.5 * (self.low + self.high)

    def to_json(self) -> dict:
        return {"uniform": [self.low, self.high]}


@dataclass(frozen=True)
class Choice:
    """One of ``values``, picked uniformly at each reset (``rng.choice(values)``)."""

    values: tuple[float, ...]

    def __init__(self, *values: float):
        if len(values) == 1 and isinstance(values[0], (list, tuple)):
            values = tuple(values[0])
        object.__setattr__(self, "values", tuple(values))

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.choice(list(self.values)))

    @property
    def corners(self) -> tuple[float, ...]:
        return self.values

    @property
    def nominal(self) -> float:
        return self.values[0]

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    def to_json(self) -> dict:
        return {"choice": list(self.values)}


Distribution = float | Uniform | Choice


def distribution(name: str, value: Any, check: Callable[[Any], float]) -> Distribution:
    """A fixed value, :class:`Uniform` or :class:`Choice`, every value validated by ``check``.

    Accepted spellings: a number; ``Uniform``/``Choice``; ``{"uniform": [lo, hi]}`` /
    ``{"choice": [...]}`` (JSON records); a tuple (lo, hi) (uniform) or a list (choice)."""
    if isinstance(value, dict):
        if set(value) == {"uniform"}:
            value = tuple(value["uniform"])
        elif set(value) == {"choice"}:
            value = list(value["choice"])
        else:
            raise FlutterInputError(f"{name} as a mapping must be {{'uniform': [low, high]}} or "
                                    f"{{'choice': [...]}}, got {value!r}")
    if isinstance(value, Uniform):
        value = (value.low, value.high)
    elif isinstance(value, Choice):
        value = list(value.values)
    if isinstance(value, tuple):
        if len(value) != 2:
            raise FlutterInputError(f"{name} range must be (low, high), got {value!r}")
        lo, hi = check(value[0]), check(value[1])
        if not lo <= hi:
            raise FlutterInputError(f"{name} range needs low <= high, got {value!r}")
        return Uniform(lo, hi)
    if isinstance(value, list):
        if not value:
            raise FlutterInputError(f"{name} list must not be empty")
        return Choice(*[check(v) for v in value])
    return check(value)


def describe(d: Distribution) -> str:
    if isinstance(d, float):
        return f"{d:g}"
    if isinstance(d, Choice):
        return "choice " + ", ".join(f"{v:g}" for v in d.values)
    return f"range [{d.low:g}, {d.high:g}]"


def corners_of(d: Distribution) -> tuple[float, ...]:
    return (d,) if isinstance(d, float) else d.corners


def nominal_of(d: Distribution) -> float:
    return d if isinstance(d, float) else d.nominal


def mean_of(d: Distribution) -> float:
    return d if isinstance(d, float) else d.mean


def sample_of(d: Distribution, rng: np.random.Generator) -> float:
    return d if isinstance(d, float) else d.sample(rng)


def json_of(d: Any) -> Any:
    return d.to_json() if isinstance(d, (Uniform, Choice)) else d
