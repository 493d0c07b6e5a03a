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

The contest (:func:`contest`, ``flutter-bench compare --contest``) fixes its pairs by a rule
instead: at each condition of the split and each design point of the ladder, the best
classical law against the best learned law, each the one of its side with the most surviving
episodes at that condition (then the lowest mean rms δ of its survivors). Both sides are
chosen alike on the same records the test reads, so a corrected p is that of the two best; the
family is every condition given, fixed before the laws' outcomes are read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.controllers.registry import entry, is_learned, policy_path
from benchmarks.measure.statistics import holm, mcnemar_exact, paired_difference
from benchmarks.report.format import episode_key
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import read_json, read_record, write_study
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


def _finite(values) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values])


def _records(ep: dict) -> tuple:
    """(survived 0/1, rms δ with NaN where failed, seed of the first record, rms δ̇ with NaN where
    failed or not recorded) of one cell's per-episode data (a split row's or the ladder's)."""
    s = np.asarray(ep["survived"], dtype=bool)
    rate = ep.get("rms_delta_rate_deg_s_per_mps")
    return (s, _finite(ep["rms_delta_deg_per_mps"]), ep.get("seed"),
            _finite(rate) if rate is not None else np.full(s.shape, np.nan))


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
    (sa, ra, seed_a, qa), (sb, rb, seed_b, qb) = a, b
    if sa.shape != sb.shape or seed_a != seed_b:
        raise FlutterInputError(f"{pair[0]} and {pair[1]} at {condition!r} ({where}) are not on common records: "
                                f"{sa.size} episodes from seed {seed_a} against {sb.size} from seed {seed_b}")
    m = mcnemar_exact(sa, sb)
    d, q = paired_difference(ra, rb), paired_difference(qa, qb)
    return {"a": pair[0], "b": pair[1], "where": where, "condition": condition, **m,
            "survival_a": float(sa.mean()), "survival_b": float(sb.mean()),
            "rms_delta_difference_deg_per_mps": d["mean_difference"], "rms_delta_difference_ci95": d["ci95"],
            "rms_delta_rate_difference_deg_s_per_mps": q["mean_difference"],
            "rms_delta_rate_difference_ci95": q["ci95"], "rms_pairs": d["pairs"]}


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


def _side(name: str) -> str | None:
    """'learned' (a learned policy's command), 'hybrid' (a learned correction on a classical
    law's command: in neither side), 'classical', or None (open loop, an oracle redesign, a law
    no longer registered)."""
    if name == "open-loop" or name.endswith(" (oracle redesign)") or name.endswith(".oracle"):
        return None
    try:
        entry(name)
    except FlutterInputError:
        return None
    if not is_learned(name):
        return "classical"
    aug = read_json(policy_path(name) / "config.json").get("augmentation") or {}
    return "hybrid" if aug.get("residual") else "learned"


def _best(records: dict) -> str:
    """The law of ``records`` (name → :func:`_records`) with the most survivors, then the lowest
    mean rms δ of its survivors, then the name."""
    def key(name):
        s, r = records[name][:2]
        return (-int(s.sum()), float(np.nanmean(r)) if s.any() else np.inf, name)

    return min(records, key=key)


def _contest_cells(evaluations: Path | None, ladder: Path | None) -> list[tuple[str, str, dict]]:
    """(condition, where, law → records) of every condition of the split folder and the ladder,
    every law that has a side (:func:`_side`)."""
    cells = []
    if evaluations is not None:
        by_law = {p.stem: _episodes(read_record(p)) for p in sorted((Path(evaluations) / "evaluations").glob("*.json"))
                  if not p.stem.endswith(".oracle")}
        if not by_law:
            raise FlutterInputError(f"--evaluations {evaluations}: no evaluations/NAME.json")
        for c in next(iter(by_law.values())):
            cells.append((c, "split", {n: ev[c] for n, ev in by_law.items() if c in ev}))
    if ladder is not None:
        lad = read_record(Path(ladder))
        for mach in sorted({r["mach"] for r in lad["rows"]}):
            laws = {r["controller"] for r in lad["rows"] if r["mach"] == mach}
            recs = {n: _records(lad["episodes"][episode_key(n, mach, PROTOCOL.design_margin, 1.0)]) for n in laws}
            cells.append((f"Mach {mach:g}, {PROTOCOL.design_margin:g} x q̄_F", "ladder", recs))
    return cells


def contest(evaluations: Path | None, ladder: Path | None) -> dict:
    """The contest (module docstring): at every condition, the best classical against the best
    learned law, exact McNemar, Holm over the conditions; A is always the classical side."""
    tests = []
    cells = _contest_cells(evaluations, ladder)
    side = {n: _side(n) for _, _, recs in cells for n in recs}  # each law's side, read once
    for condition, where, recs in cells:
        laws = {s: sorted(n for n in recs if side[n] == s) for s in ("classical", "learned", "hybrid")}
        if not laws["classical"] or not laws["learned"]:
            raise FlutterInputError(f"{condition!r} ({where}) needs a classical and a learned law; has "
                                    f"{', '.join(sorted(n for n in recs if side[n])) or 'none'}")
        a, b = (_best({n: recs[n] for n in laws[s]}) for s in ("classical", "learned"))
        tests.append({**_test(recs[a], recs[b], condition, (a, b), where), "laws": laws})
    for t, p in zip(tests, holm([t["p_value"] for t in tests])):
        t["p_holm"] = p
        t["verdict"] = ("classical better" if t["survival_a"] > t["survival_b"] else "learned better") \
            if p < ALPHA else "tie"
    count = {v: sum(t["verdict"] == v for t in tests) for v in ("classical better", "learned better", "tie")}
    return {"contest": "best classical (A) against best learned (B) at each condition", "tests": tests,
            "aggregates": [], "alpha": ALPHA, "family": f"{len(tests)} conditions, Holm", "count": count,
            "pairs": sorted({(t["a"], t["b"]) for t in tests})}


def contest_report(res: dict) -> str:
    """The contest as markdown: a row per condition and the count of each verdict."""
    def diff(d, ci, digits):
        if d is None or not ci or ci[0] is None:
            return "–"
        return f"{d:+.{digits}f} [{ci[0]:+.{digits}f}, {ci[1]:+.{digits}f}]"

    rows = [(t["where"], t["condition"], f"{t['a']} {t['survival_a']:.1%}", f"{t['b']} {t['survival_b']:.1%}",
             f"{t['only_a']}/{t['only_b']}", f"{t['p_holm']:.3g}", t["verdict"],
             diff(t["rms_delta_difference_deg_per_mps"], t["rms_delta_difference_ci95"], 2),
             diff(t["rms_delta_rate_difference_deg_s_per_mps"], t["rms_delta_rate_difference_ci95"], 0))
            for t in res["tests"]]
    c = res["count"]
    return "\n".join([
        f"At each condition the best classical law (A) against the best learned law (B), each chosen on the "
        f"condition's own records (most survivors, then lowest rms δ; a residual hybrid is on neither side); "
        f"exact McNemar, {res['family']}:", "",
        *table(("records", "condition", "best classical", "best learned", "only A / only B", "p (Holm)", "verdict",
                "rms δ A − B (deg/(m/s))", "rms δ̇ A − B (deg/s/(m/s))"), rows), "",
        "The rms differences are over the episodes both laws survive, with a 95 % paired bootstrap.", "",
        f"Classical better at {c['classical better']}, learned better at {c['learned better']}, tie at {c['tie']} "
        f"of {len(res['tests'])} conditions."]) + "\n"


def run_contest(evaluations: Path | None, ladder: Path | None, out: Path | None) -> dict:
    res = contest(evaluations, ladder)
    if out is not None:
        write_study(out, "contest", res, contest_report(res), default=float)
    return res


def from_options(pairs: list, evaluations: list[Path], ladder: Path | None, contest: bool, out: Path | None) -> str:
    """``flutter-bench compare``: the pairs' tests or the contest, written to ``out``; its report."""
    if not evaluations and ladder is None:
        raise FlutterInputError("compare needs --evaluations DIR (split evaluations) or --ladder FILE, or both")
    if contest:
        if pairs or len(evaluations) > 1:
            raise FlutterInputError("compare --contest chooses its own pairs from one --evaluations folder: give no "
                                    f"--pair and at most one --evaluations (got {len(pairs)} and {len(evaluations)})")
        return contest_report(run_contest(evaluations[0] if evaluations else None, ladder, out))
    if not pairs:
        raise FlutterInputError("compare needs --pair A B (repeatable) or --contest")
    return report(run(pairs, evaluations, ladder, out))


def run(pairs, evaluations, ladder, out: Path | None, n_resamples: int = 2000) -> dict:
    res = compare(pairs, evaluations, ladder, n_resamples)
    if out is not None:
        write_study(out, "compare", res, report(res), default=float)
    return res
