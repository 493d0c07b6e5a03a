"""Aggregate statistics of many runs over many conditions, as RL benchmarks report them.

Scores are per (law, seed, condition).  For a law ``L`` and a condition ``c``:

* normalised score s = 1 - m_L / m_ref for a cost m (rms δ or δ̇ per m/s over surviving
  episodes), m_ref the best classical law's value at that condition, floored at -1 (a run
  whose episodes all failed scores -1: :func:`normalised_scores`); survival enters as its
  own score;
* the interquartile mean (IQM) over seeds × conditions (the mean of the middle 50 %,
  ``scipy.stats.trim_mean(x, 0.25)``), with a 95 % stratified bootstrap interval: each
  condition's seeds are resampled on their own (``scipy.stats.bootstrap`` with one sample
  per condition, ``paired=False``), so the interval reflects seed-to-seed variation at fixed
  conditions;
* the probability of improvement P(X > Y): the probability that a random seed of law X
  scores above a random seed of law Y at the same condition (ties count ½), averaged over
  conditions, with its bootstrap interval;
* the performance profile: the fraction of (seed, condition) scores above each threshold.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy import stats

from flutter_env._validate import FlutterInputError


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % of the values."""
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0:
        raise FlutterInputError("iqm of no values")
    return float(stats.trim_mean(x, 0.25))


def _check(scores: np.ndarray) -> np.ndarray:
    s = np.asarray(scores, dtype=float)
    if s.ndim != 2 or s.shape[0] < 1 or s.shape[1] < 1:
        raise FlutterInputError(f"scores must be a (seeds, conditions) array, got shape {s.shape}")
    if not np.all(np.isfinite(s)):
        raise FlutterInputError("scores must be finite (give failed runs a finite worst score)")
    return s


def iqm_ci(scores: np.ndarray, confidence: float = 0.95, n_resamples: int = 2000, seed: int = 0) -> dict:
    """IQM over seeds × conditions of a (seeds, conditions) score array, with its stratified
    bootstrap interval (module docstring)."""
    s = _check(scores)
    point = iqm(s)
    if s.shape[0] < 2:
        return {"iqm": point, "ci95": [None, None], "seeds": int(s.shape[0]), "conditions": int(s.shape[1])}
    samples = [s[:, j] for j in range(s.shape[1])]

    def stat(*cols, axis=-1):
        return stats.trim_mean(np.concatenate(cols, axis=axis), 0.25, axis=axis)

    res = stats.bootstrap(samples, stat, paired=False, vectorized=True, confidence_level=confidence,
                          n_resamples=n_resamples, method="percentile", random_state=np.random.default_rng(seed))
    return {"iqm": point, "ci95": [float(res.confidence_interval.low), float(res.confidence_interval.high)],
            "seeds": int(s.shape[0]), "conditions": int(s.shape[1])}


def probability_of_improvement(x: np.ndarray, y: np.ndarray, confidence: float = 0.95, n_resamples: int = 2000,
                               seed: int = 0) -> dict:
    """P(X > Y) of two (seeds, conditions) score arrays on the same conditions (module
    docstring), with a stratified bootstrap interval over both laws' seeds."""
    X, Y = _check(x), _check(y)
    if X.shape[1] != Y.shape[1]:
        raise FlutterInputError(f"x and y must share their conditions, got {X.shape[1]} and {Y.shape[1]}")
    m = X.shape[1]

    def poi(*cols, axis=-1):
        xs, ys = cols[:m], cols[m:]
        vals = []
        for a, b in zip(xs, ys):
            d = a[..., :, None] - b[..., None, :]
            vals.append(np.mean((d > 0) + 0.5 * (d == 0), axis=(-2, -1)))
        return np.mean(vals, axis=0)

    point = float(poi(*[X[:, j] for j in range(m)], *[Y[:, j] for j in range(m)]))
    if min(X.shape[0], Y.shape[0]) < 2:
        return {"probability": point, "ci95": [None, None]}
    res = stats.bootstrap([X[:, j] for j in range(m)] + [Y[:, j] for j in range(m)], poi, paired=False,
                          vectorized=True, confidence_level=confidence, n_resamples=n_resamples, method="percentile",
                          random_state=np.random.default_rng(seed))
    return {"probability": point, "ci95": [float(res.confidence_interval.low), float(res.confidence_interval.high)]}


def performance_profile(scores: np.ndarray, thresholds: Sequence[float]) -> np.ndarray:
    """Fraction of (seed, condition) scores above each threshold."""
    s = _check(scores).ravel()
    return np.array([float(np.mean(s > t)) for t in thresholds])


def normalised_scores(values: np.ndarray, reference: np.ndarray, survival: np.ndarray | None = None) -> np.ndarray:
    """s = 1 - m / m_ref per (seed, condition) for a cost m (lower is better) against the best
    classical law's m_ref at each condition: 0 is as good as the best classical law, positive
    is better, and a run whose episodes all failed (m NaN, or survival 0) scores -1."""
    v = np.asarray(values, dtype=float)
    ref = np.asarray(reference, dtype=float)
    if ref.ndim != 1 or v.ndim != 2 or v.shape[1] != ref.size:
        raise FlutterInputError(f"values (seeds, conditions) and reference (conditions,) disagree: "
                                f"{v.shape}, {ref.shape}")
    if np.any(~np.isfinite(ref)) or np.any(ref <= 0):
        raise FlutterInputError("reference values must be finite and > 0 at every condition")
    s = 1.0 - v / ref[None, :]
    bad = ~np.isfinite(s)
    if survival is not None:
        bad |= np.asarray(survival, dtype=float) <= 0
    return np.where(bad, -1.0, np.maximum(s, -1.0))
