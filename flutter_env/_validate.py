"""Argument checks shared by the physics modules.

Every check raises :class:`FlutterInputError` (a ``ValueError``) whose message names the
parameter, the offending value and the valid range, so that bad input never propagates
into a silent NaN.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class FlutterInputError(ValueError):
    """Raised for an argument outside its valid range."""


class FlutterTypeError(FlutterInputError, TypeError):
    """An argument of the wrong type (text where a number is due): a ``TypeError`` as Python
    raises for one, and a :class:`FlutterInputError`."""


#: The declared top of every count and length a caller may ask for, by the argument's name
#: (one place: :func:`check_count` and :func:`check_positive` refuse a value above it before
#: any work; a larger study runs in parts).
LIMITS: dict[str, float] = {
    "seed": 2**32 - 1,  # numpy's and torch's seed range
    "seeds": 1000, "episodes": 100_000, "split_episodes": 100_000, "eval_episodes": 4096, "tests": 10**6,
    "n_envs": 4096, "num_envs": 4096, "jobs": 1024, "timesteps": 2 * 10**9, "max_episode_steps": 10**7,
    "duration": 3600.0, "eval_duration": 3600.0,  # s
    "band_factor": 50.0,  # the gust filter's band top in multiples of the highest mode
}


class FlutterStateError(FlutterInputError, RuntimeError):
    """A call the object's state does not allow (a ``step`` after the episode ended, before
    ``reset``): a ``RuntimeError`` as well as a :class:`FlutterInputError`."""


class UnknownArgumentError(FlutterTypeError):
    """An unexpected keyword argument: a ``TypeError`` as Python raises for one (wrappers such
    as torchrl's drop an argument only on a ``TypeError``), and a :class:`FlutterInputError`."""


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value)


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as float, raising if it is not a finite real number (text is a
    :class:`FlutterTypeError`: parse it first)."""
    if isinstance(value, (str, bytes)):
        raise FlutterTypeError(f"{name} must be a real number, got the text {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FlutterInputError(f"{name} must be a real number, got {_fmt(value)}") from None
    if not math.isfinite(v):
        raise FlutterInputError(f"{name} must be finite, got {_fmt(value)}")
    return v


def check_positive(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as float if finite and > 0 (and at most :data:`LIMITS`' top for ``name``)."""
    v = check_finite(name, value)
    top = LIMITS.get(name, math.inf)
    if v <= 0.0 or v > top:
        u = f" {unit}" if unit else ""
        raise FlutterInputError(f"{name} must be > 0{u} (valid range (0, {top:g}]), got {_fmt(v)}")
    return v


def check_count(name: str, value: Any, low: int = 1) -> int:
    """Return ``value`` as int if it is an integer (not a bool) >= ``low`` (and at most
    :data:`LIMITS`' top for ``name``)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise FlutterTypeError(f"{name} must be an integer >= {low}, got {value!r}")
    if value < low:
        raise FlutterInputError(f"{name} must be an integer >= {low}, got {value!r}")
    top = LIMITS.get(name)
    if top is not None and value > top:
        raise FlutterInputError(f"{name} must be an integer in [{low}, {int(top)}], got {value!r}")
    return int(value)


def check_nonnegative(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as float if finite and >= 0."""
    v = check_finite(name, value)
    if v < 0.0:
        u = f" {unit}" if unit else ""
        raise FlutterInputError(f"{name} must be >= 0{u} (valid range [0, inf)), got {_fmt(v)}")
    return v


def check_choice(name: str, value: Any, valid: tuple) -> Any:
    """Return ``value`` if it is one of ``valid`` (a value of another type than the choices: a
    :class:`FlutterTypeError`)."""
    if valid and all(isinstance(v, str) for v in valid) and not isinstance(value, str):
        raise FlutterTypeError(f"{name} must be one of {valid}, got {value!r} of type {type(value).__name__}")
    if value not in valid:
        raise FlutterInputError(f"{name} must be one of {valid}, got {value!r}")
    return value


def check_range(name: str, value: Any, low: float, high: float, *, low_open: bool = False,
                high_open: bool = False, unit: str = "") -> float:
    """Return ``value`` as float if it lies in the interval given by ``low``/``high``."""
    v = check_finite(name, value)
    bad_low = v <= low if low_open else v < low
    bad_high = v >= high if high_open else v > high
    if bad_low or bad_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        u = f" {unit}" if unit else ""
        raise FlutterInputError(f"{name} must lie in {lb}{low:g}, {high:g}{hb}{u}, got {_fmt(v)}")
    return v


def check_mach(mach: Any) -> float:
    """Subsonic Mach number, 0 <= M < 1 (the doublet-lattice kernel is subsonic only)."""
    return check_range("mach", mach, 0.0, 1.0, high_open=True)


def check_k_table(k: Any) -> np.ndarray:
    """A table of reduced frequencies: finite, non-negative, strictly increasing, with k = 0."""
    arr = np.asarray(k, dtype=float).ravel()
    if arr.size < 2:
        raise FlutterInputError(f"k_reduced needs at least 2 values, got {arr.tolist()}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise FlutterInputError(f"k_reduced must be finite and >= 0, got {arr.tolist()}")
    if np.any(np.diff(arr) <= 0.0):
        raise FlutterInputError(f"k_reduced must be strictly increasing, got {arr.tolist()}")
    if arr[0] != 0.0:
        raise FlutterInputError(
            f"k_reduced must start with k = 0 (the steady value anchors the rational fit), "
            f"got first value {arr[0]:g}")
    return arr


def check_array_finite(name: str, arr: np.ndarray) -> np.ndarray:
    """Raise if an array holds NaN or inf (guards third-party kernels that fail silently)."""
    a = np.asarray(arr)
    if not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise FlutterInputError(f"{name} contains {bad} non-finite values")
    return a
