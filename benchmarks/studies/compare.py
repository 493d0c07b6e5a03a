"""Paired comparisons of two laws on common records: ``flutter-bench compare``.

For each pair (A, B), on test-split evaluations (:func:`benchmarks.studies.sweep.evaluate_on_split`'s
files) and on the ladder's reporting records (``ladder.json``):

* per condition, the exact McNemar test of the paired survival outcomes
  (:func:`benchmarks.measure.statistics.mcnemar_exact`), and Holm's correction over every test of the
  call (the declared family: every pair × condition given);
* on the split, the aggregate survival difference (the mean over conditions of A's survival
  minus B's) with a percentile bootstrap that resamples the episode index jointly across the
  conditions, since episode e of every condition shares its seed (records shared across
  conditions are resampled together);
* the rms δ difference over the episodes both survive (:func:`benchmarks.measure.statistics.paired_difference`).

A claim "A beats B" at a condition is a corrected p < 0.05 with A's survival the higher.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.measure.statistics import holm, mcnemar_exact, paired_difference
from benchmarks.report.format import episode_key
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_record, write_study
from flutter_env.records.markdown import table

ALPHA = 0.05


def _split_file(name: str, folders: list[Path]) -> dict:
    slug = name.replace(" (oracle redesign)", ".oracle")
    for f in folders:
        p = Path(f) / "evaluations" / f"{slug}.json"
        if p.is_file():
            return read_record(p)
    raise FlutterInputError(f"no split evaluation of {name!r} in {', '.join(str(f) for f in folders)} "
                            "(each folder's evaluations/NAME.json)")


def _records(ep: dict) -> tuple:
    """(survived 0/1, rms δ with NaN where failed, seed of the first record) of one cell's
    per-episode data (a split row's or the ladder's)."""
    return (np.asarray(ep["survived"], dtype=bool),
            np.array([np.nan if v is None else float(v) for v in ep["rms_delta_deg_per_mps"]]), ep.get("seed"))


def _episodes(ev: dict) -> dict:
    """Condition → :func:`_records` of a split evaluation."""
    out = {}
    for row in ev["rows"]:
        ep = row.get("episode_data")
        if ep is None:
            raise FlutterInputError(f"evaluation row {row.get('condition')!r} has no per-episode data")
        out[row["condition"]] = _records(ep)
    return out


def _test(a, b, condition: str, pair: tuple[str, str], where: str) -> dict:
    (sa, ra, seed_a), (sb, rb, seed_b) = a, b
    if sa.shape != sb.shape or seed_a != seed_b:
        raise FlutterInputError(f"{pair[0]} and {pair[1]} at {condition!r} ({where}) are not on common records: "
                                f"{sa.size} episodes from seed {seed_a} against {sb.size} from seed {seed_b}")
    m = mcnemar_exact(sa, sb)
    d = paired_difference(ra, rb)
    return {"a": pair[0], "b": pair[1], "where": where, "condition": condition, **m,
            "survival_a": float(sa.mean()), "survival_b": float(sb.mean()),
            "rms_delta_difference_deg_per_mps": d["mean_difference"], "rms_delta_difference_ci95": d["ci95"],
            "rms_pairs": d["pairs"]}


def joint_survival_difference(a: dict, b: dict, conditions: list[str], n_resamples: int = 2000,
                              seed: int = 0) -> dict:
    """Mean over ``conditions`` of A's survival minus B's, with the joint bootstrap (module
    docstring): one resampled set of episode indices for every condition."""
    A = np.array([a[c][0] for c in conditions], dtype=float)
    B = np.array([b[c][0] for c in conditions], dtype=float)
    n = A.shape[1]
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_resamples, n))
    d = (A - B)[:, idx].mean(axis=2).mean(axis=0)
    lo, hi = np.percentile(d, [2.5, 97.5])
    return {"difference": float((A - B).mean()), "ci95": [float(lo), float(hi)], "episodes": n,
            "conditions": len(conditions), "resamples": n_resamples}


def compare(pairs: list[tuple[str, str]], evaluations: list[Path] | None = None, ladder: Path | None = None,
            n_resamples: int = 2000) -> dict:
    """Every pair's tests (module docstring) on the split evaluations in ``evaluations`` and on
    the ladder file ``ladder``; Holm over all of them."""
    tests, aggregates = [], []
    lad = None if ladder is None else read_record(Path(ladder))
    for pair in pairs:
        if evaluations:
            ea, eb = (_episodes(_split_file(n, evaluations)) for n in pair)
            names = [c for c in ea if c in eb]
            if not names:
                raise FlutterInputError(f"{pair[0]} and {pair[1]} share no test condition")
            tests += [_test(ea[c], eb[c], c, pair, "split") for c in names]
            aggregates.append({"a": pair[0], "b": pair[1],
                               **joint_survival_difference(ea, eb, names, n_resamples)})
        if lad is not None:
            for mach in sorted({r["mach"] for r in lad["rows"]}):
                ep = []
                for n in pair:
                    key = episode_key(n, mach, PROTOCOL.design_margin, 1.0)
                    if key not in lad["episodes"]:
                        raise FlutterInputError(f"{ladder} has no row {key!r}: run the ladder with --laws {n} --update")
                    ep.append(_records(lad["episodes"][key]))
                tests.append(_test(ep[0], ep[1], f"Mach {mach:g}, {PROTOCOL.design_margin:g} x q̄_F", pair, "ladder"))
    for t, p in zip(tests, holm([t["p_value"] for t in tests])):
        t["p_holm"] = p
        t["verdict"] = ("A better" if t["survival_a"] > t["survival_b"] else "B better") if p < ALPHA else "tie"
    return {"pairs": [list(p) for p in pairs], "tests": tests, "aggregates": aggregates, "alpha": ALPHA,
            "family": f"{len(tests)} tests, Holm"}


def report(res: dict) -> str:
    """The comparison as markdown."""
    rows = [(f"{t['a']} vs {t['b']}", t["where"], t["condition"], f"{t['survival_a']:.3f}", f"{t['survival_b']:.3f}",
             f"{t['only_a']}/{t['only_b']}", f"{t['p_holm']:.3g}", t["verdict"]) for t in res["tests"]]
    out = [f"Paired comparisons ({res['family']}; exact McNemar; A better / B better where the corrected p < "
           f"{res['alpha']:g}):", "",
           *table(("A vs B", "records", "condition", "survival A", "survival B", "only A / only B", "p (Holm)",
                   "verdict"), rows)]
    if res["aggregates"]:
        out += ["", "Aggregate survival difference over the split's conditions (A − B; 95 % bootstrap over the "
                "records, resampled jointly across conditions):", ""]
        out += table(("A vs B", "difference", "95 % interval", "episodes × conditions"),
                     [(f"{g['a']} vs {g['b']}", f"{g['difference']:+.3f}",
                       f"[{g['ci95'][0]:+.3f}, {g['ci95'][1]:+.3f}]", f"{g['episodes']} × {g['conditions']}")
                      for g in res["aggregates"]])
    return "\n".join(out) + "\n"


def run(pairs, evaluations, ladder, out: Path | None, n_resamples: int = 2000) -> dict:
    res = compare(pairs, evaluations, ladder, n_resamples)
    if out is not None:
        write_study(out, "compare", res, report(res), default=float)
    return res
