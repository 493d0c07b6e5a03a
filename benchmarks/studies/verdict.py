"""The verdict on the test split: every law over every condition, with intervals and paired tests.

Input: each law's :func:`benchmarks.studies.sweep.evaluate_on_split` result (per-episode data on the
split's common records); a *family* is a learned algorithm × observation with its seeds, a
*classical* law is designed once per Mach number on the nominal model and frozen (one "seed"),
and a row named "<law> (oracle redesign)" is that law redesigned per test condition (shown
beside, never its score).

Per law, over **all** conditions (a condition where every law fails counts 0 for every law):

* survival: the mean over seeds × conditions (each condition weighted alike) and the IQM of the
  seed × condition cells (25 % trimmed at each end, ``scipy.stats.trim_mean``);
* rms δ score per (seed, condition): s = 1 - rms δ / rms δ_ref with rms δ_ref the lowest
  seed-mean rms δ of any law in the comparison that survives there (oracle rows excluded: they
  are scored against the same reference, but do not set it); -1 where the seed survives no
  episode; 0 for every law where no law survives;
* intervals: the hierarchical bootstrap (:func:`benchmarks.measure.statistics.hierarchical_bootstrap`:
  records within conditions, shared by all laws, and each law's seeds), 95 % percentile; for a
  law with one seed they cover the records only;
* P(improvement) of each family over each classical law on survival: the probability that a
  random seed of the family survives more of a condition's episodes than the classical law
  (ties ½), averaged over conditions, with the same bootstrap's interval;
* per condition, each family against each classical law: the exact sign test on the records
  (the family's survival averaged over its seeds against the law's 0/1; the exact McNemar test
  for one seed), Holm's correction over all of them; "wins"/"loses" only where the corrected
  p < 0.05, else "tie".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import stats

from benchmarks.measure.statistics import hierarchical_bootstrap, holm, paired_sign_test, performance_profile
from flutter_env._validate import FlutterInputError

ORACLE = " (oracle redesign)"
ALPHA = 0.05
TRIM = 0.25
TRIM_NOTE = f"{TRIM:.0%} of the seed x condition cells at each end"


def law_arrays(evaluations: dict, runs: list[str], names: list[str]) -> dict:
    """Per-episode arrays (seeds = runs, conditions, episodes): survived (0/1) and rms δ (NaN
    where the episode failed)."""
    surv, rms = [], []
    for r in runs:
        by = {row["condition"]: row for row in evaluations[r]["rows"]}
        s_r, m_r = [], []
        for n in names:
            ep = by[n].get("episode_data")
            if ep is None:
                raise FlutterInputError(f"evaluation of {r!r} has no per-episode data (written by an earlier "
                                        "version): delete its evaluations/ file to rerun it")
            s_r.append(np.asarray(ep["survived"], dtype=float))
            m_r.append(np.array([np.nan if v is None else float(v) for v in ep["rms_delta_deg_per_mps"]]))
        surv.append(s_r)
        rms.append(m_r)
    return {"survived": np.array(surv), "rms": np.array(rms)}


def _cells(a: dict) -> tuple[np.ndarray, np.ndarray]:
    """(seed × condition survival, mean rms δ of the surviving episodes, NaN where none)."""
    s = a["survived"].mean(axis=2)
    n = np.isfinite(a["rms"]).sum(axis=2)
    tot = np.where(np.isfinite(a["rms"]), a["rms"], 0.0).sum(axis=2)
    return s, np.where(n > 0, tot / np.maximum(n, 1), np.nan)


def scores(laws: dict) -> dict:
    """Per law the (seeds, conditions) survival and rms δ score (module docstring)."""
    cells = {n: _cells(a) for n, a in laws.items()}
    C = next(iter(cells.values()))[0].shape[1]
    ref = np.full(C, np.nan)
    for _, m in (v for n, v in cells.items() if not n.endswith(ORACLE)):
        with np.errstate(invalid="ignore"):
            law_mean = np.array([np.nanmean(m[:, j]) if np.isfinite(m[:, j]).any() else np.nan for j in range(C)])
        ref = np.fmin(ref, law_mean)
    out = {}
    for n, (s, m) in cells.items():
        sc = np.where(np.isfinite(m), 1.0 - m / np.where(np.isfinite(ref), ref, 1.0), -1.0)
        sc = np.where(np.isfinite(ref)[None, :], np.maximum(sc, -1.0), 0.0)
        out[n] = {"survival": s, "score": sc}
    return out


def poi(x: np.ndarray, y: np.ndarray) -> float:
    """P(a random seed of x beats one of y at a condition), ties ½, averaged over conditions."""
    d = x[:, None, :] - y[None, :, :]
    return float(np.mean(np.mean((d > 0) + 0.5 * (d == 0), axis=(0, 1))))


def statistic(families: list[str], classical: list[str]):
    """The bootstrap's statistic: every aggregate of the module docstring as a flat mapping."""
    def f(laws: dict) -> dict:
        sc = scores(laws)
        out = {}
        for n, d in sc.items():
            out[f"{n}|survival_mean"] = float(d["survival"].mean())
            out[f"{n}|survival_iqm"] = float(stats.trim_mean(d["survival"].ravel(), TRIM))
            out[f"{n}|score_mean"] = float(d["score"].mean())
            out[f"{n}|score_iqm"] = float(stats.trim_mean(d["score"].ravel(), TRIM))
        for fam in families:
            for c in classical:
                out[f"{fam}|poi_survival|{c}"] = poi(sc[fam]["survival"], sc[c]["survival"])
        return out

    return f


def condition_tests(laws: dict, families: list[str], classical: list[str], names: list[str]) -> list[dict]:
    """Per condition, each family against each classical law (module docstring), Holm-corrected."""

    tests = []
    for j, cname in enumerate(names):
        for fam in families:
            a = laws[fam]["survived"][:, j, :].mean(axis=0)
            for c in classical:
                t = paired_sign_test(a, laws[c]["survived"][0, j, :])
                tests.append({"condition": cname, "family": fam, "classical": c, **t})
    for t, p in zip(tests, holm([t["p_value"] for t in tests])):
        t["p_holm"] = p
        t["verdict"] = ("tie" if p >= ALPHA else ("wins" if t["difference"] > 0 else "loses"))
    return tests


def aggregate(evaluations: dict, families: dict[str, list[str]], classical, conditions: Sequence[str],
              n_resamples: int = 2000) -> dict:
    """The verdict of the module docstring.  ``evaluations`` maps a law (run, classical or
    oracle name) to its split evaluation; ``families`` a family to its runs; ``conditions``:
    the split's condition names, in its order."""

    names = list(conditions)
    classical = [c for c in classical if c in evaluations]
    oracle = [n for n in evaluations if n.endswith(ORACLE)]
    laws = {fam: law_arrays(evaluations, runs, names) for fam, runs in families.items()}
    laws.update({c: law_arrays(evaluations, [c], names) for c in classical + oracle})
    fams = list(families)
    boot = hierarchical_bootstrap(laws, statistic(fams, classical), n_resamples=n_resamples)
    sc = scores(laws)
    thresholds = np.linspace(-1.0, 1.0, 41)
    out: dict = {"conditions": names, "episodes": int(next(iter(laws.values()))["survived"].shape[2]),
                 "aggregation": {"conditions": "all", "iqm_trim": TRIM_NOTE,
                                 "interval": f"hierarchical bootstrap over seeds and gust records, {n_resamples} "
                                             "resamples, 95 % percentile (records only for one-seed laws)",
                                 "tests": "exact sign test (McNemar for one seed) per condition, Holm over all"},
                 "laws": {}, "families": {}, "classical": {}}
    for n in laws:
        kind = "family" if n in families else ("oracle" if n in oracle else "classical")
        e = {"kind": kind, "seeds": int(laws[n]["survived"].shape[0]),
             "survival_per_condition": sc[n]["survival"].mean(axis=0).tolist(),
             **{k: boot[f"{n}|{k}"] for k in ("survival_mean", "survival_iqm", "score_mean", "score_iqm")}}
        out["laws"][n] = e
    for fam, runs in families.items():
        out["families"][fam] = {"runs": runs, **out["laws"][fam],
                                "profile": {"thresholds": thresholds.tolist(),
                                            "fraction": performance_profile(sc[fam]["score"], thresholds).tolist()},
                                "probability_of_improvement": {c: boot[f"{fam}|poi_survival|{c}"] for c in classical}}
    for c in classical + oracle:
        out["classical"][c] = out["laws"][c]
    out["tests"] = condition_tests(laws, fams, classical, names)
    return out


