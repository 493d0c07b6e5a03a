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


# -- paired comparisons on common gust records ---------------------------------------------
#
# Two laws evaluated on the same records (episode e of both met the same gust) are compared
# episode by episode:
#
# * survival: the exact McNemar test — of the n_ab episodes only A survived and n_ba only B
#   survived, under H0 each discordant episode is A's with probability ½: p = the two-sided
#   binomial test of n_ab in n_ab + n_ba (``scipy.stats.binomtest``); concordant episodes carry
#   no information about the difference;
# * rms δ: the mean of rms_A - rms_B over the episodes both survive, with a paired bootstrap
#   95 % interval (``scipy.stats.bootstrap`` with ``paired=True``: episodes resampled whole);
# * time to failure: the Kaplan–Meier estimate with the episodes that survive censored at the
#   episode's end (``scipy.stats.ecdf`` on ``CensoredData``), its median (None while survival
#   stays above ½) and the hazard over the episode (failures per episode-second of exposure,
#   in equal time bins).
# Several pairs at once: Holm's step-down correction of the McNemar p-values
# (:func:`holm`), and a difference is called significant only where the corrected p < α.


def mcnemar_exact(a: np.ndarray, b: np.ndarray) -> dict:
    """Exact McNemar test of paired survival outcomes ``a``, ``b`` (booleans per episode)."""
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise FlutterInputError(f"paired outcomes must be two equal non-empty vectors, got {a.shape} and {b.shape}")
    n_ab, n_ba = int(np.sum(a & ~b)), int(np.sum(~a & b))
    p = 1.0 if n_ab + n_ba == 0 else float(stats.binomtest(n_ab, n_ab + n_ba, 0.5).pvalue)
    return {"episodes": int(a.size), "only_a": n_ab, "only_b": n_ba, "both": int(np.sum(a & b)),
            "neither": int(np.sum(~a & ~b)), "difference": float(a.mean() - b.mean()), "p_value": p}


def paired_difference(a: np.ndarray, b: np.ndarray, confidence: float = 0.95, n_resamples: int = 2000,
                      seed: int = 0) -> dict:
    """Mean of a - b over the pairs where both are finite (the episodes both laws survive),
    with a paired bootstrap interval (None with fewer than 2 pairs)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise FlutterInputError(f"paired values must have one shape, got {a.shape} and {b.shape}")
    both = np.isfinite(a) & np.isfinite(b)
    n = int(both.sum())
    if n == 0:
        return {"pairs": 0, "mean_difference": None, "ci95": [None, None]}
    d = a[both] - b[both]
    point = float(d.mean())
    if n < 2 or np.all(d == d[0]):
        return {"pairs": n, "mean_difference": point, "ci95": [point, point] if n >= 2 else [None, None]}
    res = stats.bootstrap((a[both], b[both]), lambda x, y, axis=-1: np.mean(x - y, axis=axis), paired=True,
                          vectorized=True, confidence_level=confidence, n_resamples=n_resamples, method="percentile",
                          random_state=np.random.default_rng(seed))
    return {"pairs": n, "mean_difference": point,
            "ci95": [float(res.confidence_interval.low), float(res.confidence_interval.high)]}


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values (family-wise error control), in the input order."""
    p = np.asarray(p_values, dtype=float)
    m = p.size
    order = np.argsort(p)
    adj = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adj[i] = running
    return adj.tolist()


def kaplan_meier(time_s: np.ndarray, failed: np.ndarray, duration_s: float, bins: int = 6) -> dict:
    """Kaplan–Meier survival of time to failure (``failed`` False: censored at ``time_s``),
    its median time to failure (None while the estimate stays above ½) and the hazard in
    ``bins`` equal bins of [0, duration_s] (failures / episode-seconds at risk)."""
    t, f = np.asarray(time_s, dtype=float), np.asarray(failed, dtype=bool)
    if t.shape != f.shape or t.ndim != 1 or t.size == 0:
        raise FlutterInputError(f"times and failure flags must be two equal non-empty vectors, got {t.shape}, "
                                f"{f.shape}")
    data = stats.CensoredData(uncensored=t[f], right=t[~f])
    sf = stats.ecdf(data).sf
    grid = np.linspace(0.0, duration_s, 61)
    s = sf.evaluate(grid)
    k = np.flatnonzero(sf.probabilities <= 0.5)
    median = float(sf.quantiles[k[0]]) if k.size else None
    edges = np.linspace(0.0, duration_s, bins + 1)
    hazard = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        exposure = float(np.sum(np.clip(t, lo, hi) - lo))
        events = int(np.sum(f & (t > lo) & (t <= hi)))
        hazard.append(events / exposure if exposure > 0 else None)
    return {"time_s": grid.tolist(), "survival": [float(v) for v in s], "median_time_to_failure_s": median,
            "hazard_edges_s": edges.tolist(), "hazard_per_s": hazard, "failures": int(f.sum()), "episodes": int(t.size)}


# -- every test condition, seeds and records together ---------------------------------------
#
# A law's per-episode outcomes on the test split form an array (seeds, conditions, episodes)
# on common records: episode e of condition c met the same gust for every law and seed, and
# the split's conditions share their records too (episode e of every condition has one seed),
# so outcomes correlate across conditions.  The hierarchical bootstrap resamples both levels:
# the records (one draw of episode indices shared by every law, so that comparisons stay
# paired, and — ``joint_records`` — by every condition, so that the correlation across
# conditions is kept; otherwise one draw a condition) and each law's seeds (with replacement);
# its percentile interval covers seed-to-seed and record-to-record variation.  A law with one
# seed (a classical law, a single policy) gets an interval over records only.


def hierarchical_bootstrap(laws: dict, statistic, n_resamples: int = 2000, seed: int = 0,
                           confidence: float = 0.95, joint_records: bool = True) -> dict:
    """Point value and percentile interval of each entry of ``statistic(laws)`` (a mapping
    name -> float) under the resampling above.  ``laws``: name -> mapping of per-episode
    arrays (seeds, conditions, episodes) of one shape per law (e.g. survived, rms);
    ``joint_records``: the conditions share their records (one draw for all of them)."""
    shapes = {n: next(iter(v.values())).shape for n, v in laws.items()}
    ce = {s[1:] for s in shapes.values()}
    if len(ce) != 1 or any(len(s) != 3 for s in shapes.values()):
        raise FlutterInputError(f"every law needs (seeds, conditions, episodes) arrays on the same records, "
                                f"got {shapes}")
    C, E = ce.pop()
    point = statistic(laws)
    rng = np.random.default_rng(seed)
    draws = {k: [] for k in point}
    for _ in range(int(n_resamples)):
        ep = np.broadcast_to(rng.integers(0, E, size=E), (C, E)) if joint_records else rng.integers(0, E, size=(C, E))
        res = {}
        for n, arrays in laws.items():
            s = rng.integers(0, shapes[n][0], size=shapes[n][0])
            idx = np.broadcast_to(ep, (s.size, C, E))
            res[n] = {k: np.take_along_axis(a[s], idx, axis=2) for k, a in arrays.items()}
        for k, v in statistic(res).items():
            draws[k].append(v)
    a = (1 - confidence) / 2
    out = {}
    for k, v in point.items():
        d = np.asarray(draws[k], dtype=float)
        d = d[np.isfinite(d)]
        out[k] = {"value": v, "ci95": [float(np.quantile(d, a)), float(np.quantile(d, 1 - a))] if d.size else
                  [None, None]}
    return out


def paired_sign_test(a: np.ndarray, b: np.ndarray) -> dict:
    """Exact two-sided sign test of per-record outcomes ``a``, ``b`` in [0, 1] (a family's
    survival averaged over its seeds, or one law's 0/1): records where a > b against a < b;
    for two single laws it is the exact McNemar test."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1 or a.size == 0:
        raise FlutterInputError(f"paired outcomes must be two equal non-empty vectors, got {a.shape} and {b.shape}")
    up, down = int(np.sum(a > b)), int(np.sum(a < b))
    p = 1.0 if up + down == 0 else float(stats.binomtest(up, up + down, 0.5).pvalue)
    return {"records": int(a.size), "a_better": up, "b_better": down, "difference": float(a.mean() - b.mean()),
            "p_value": p}
