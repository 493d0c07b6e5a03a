"""One home for the reports' number formatting."""

from __future__ import annotations

import math


def fmt(x, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:{spec}}"


def ci(v: dict, pct: bool = True) -> str:
    """A value with its 95 % interval, ``{"value": v, "ci95": [lo, hi]}``: "v [lo, hi]" in % (or
    to three decimals), '–' for a missing end."""
    def f(x):
        return "–" if x is None else (f"{x:.1%}" if pct else f"{x:.3f}")

    return f"{f(v['value'])} [{f(v['ci95'][0])}, {f(v['ci95'][1])}]"


def margin(x, stable: bool, sign: str = "") -> str:
    """A margin: '∞' where a stable loop has no crossover, '–' where the loop is unstable."""
    if x is None:
        return f"{sign}∞" if stable else "–"
    return fmt(x, ".3g")


def episode_key(controller: str, mach: float, ratio: float, gust: float) -> str:
    """The key of a cell's per-episode data in ``results.json`` → ``episodes`` (and the ladder's)."""
    return f"{controller}|M{mach:g}|q{ratio:g}|g{gust:g}"
