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
