"""Timing helper shared by the speed scripts."""

from __future__ import annotations

import time
from typing import Callable


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """Shortest wall time (s) of ``repeat`` calls: the least disturbed measurement."""
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def rate(step: Callable[[], object], n_steps: int, per_call: int) -> float:
    """Items a second of ``n_steps`` calls of ``step`` (after one warm call), ``per_call`` items each."""
    step()
    t = time.perf_counter()
    for _ in range(n_steps):
        step()
    return n_steps * per_call / (time.perf_counter() - t)


def print_results(res: dict, as_json: bool, unit: str = "") -> None:
    """Print a speed script's results as JSON or aligned lines (floats × 1e3 for ``unit='ms'``)."""
    import json

    if as_json:
        print(json.dumps(res, indent=2))
        return
    for k, v in res.items():
        if isinstance(v, float):
            print(f"{k:<36} {v * 1e3:.2f} ms" if unit == "ms" else
                  f"{k:<36} {v:,.1f}" if abs(v) >= 10 else f"{k:<36} {v:.3g}")
        else:
            print(f"{k:<36} {v}")
