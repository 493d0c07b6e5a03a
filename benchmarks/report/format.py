"""One home for the reports' number formatting."""

from __future__ import annotations

import math


def fmt(x, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:{spec}}"


def margin(x, stable: bool, sign: str = "") -> str:
    """A margin: '∞' where a stable loop has no crossover, '–' where the loop is unstable."""
    if x is None:
        return f"{sign}∞" if stable else "–"
    return fmt(x, ".3g")


def episode_key(controller: str, mach: float, ratio: float, gust: float) -> str:
    """The key of a cell's per-episode data in ``results.json`` → ``episodes`` (and the ladder's)."""
    return f"{controller}|M{mach:g}|q{ratio:g}|g{gust:g}"
