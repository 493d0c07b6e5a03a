"""The ladder's report (:mod:`benchmarks.studies.ladder`): survival and rms at each Mach number's design
point, the paired ranking, and the reference law against every other on the same records."""

from __future__ import annotations

import numpy as np

from benchmarks.measure.statistics import holm, mcnemar_exact, paired_difference
from benchmarks.report.format import episode_key
from benchmarks.report.format import fmt as _fmt
from benchmarks.report.suite import pair_verdict, paired_table
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records import markdown

#: the law every other is tested against in the ladder's report
REFERENCE = "lqg-gust"


def against_reference(ladder: dict, mach: float, reference: str = REFERENCE) -> str:
    """Markdown: ``reference`` against every other law at ``mach`` on the same records (exact
    McNemar, Holm over the laws; paired bootstrap interval of the rms δ difference at the
    Bonferroni level 1 − 0.05/m for the m laws)."""

    eps = ladder["episodes"]
    ref = eps.get(episode_key(reference, mach, PROTOCOL.design_margin, 1.0))
    others = [r["controller"] for r in ladder["rows"] if r["mach"] == mach and r["controller"] != reference]
    if ref is None or not others:
        return ""
    a = np.array(ref["survived"], bool)
    ra = np.array([np.nan if v is None else v for v in ref["rms_delta_deg_per_mps"]], float)
    level = 1.0 - 0.05 / len(others)
    tests, diffs = [], []
    for o in others:
        d = eps[episode_key(o, mach, PROTOCOL.design_margin, 1.0)]
        tests.append(mcnemar_exact(a, np.array(d["survived"], bool)))
        rb = np.array([np.nan if v is None else v for v in d["rms_delta_deg_per_mps"]], float)
        diffs.append(paired_difference(ra, rb, confidence=level))
    adj = holm([t["p_value"] for t in tests])
    rows = [(o, f"{t['only_a']} / {t['only_b']}", f"{t['p_value']:.3g} ({p:.3g})", *pair_verdict(t, p, d))
            for o, t, p, d in zip(others, tests, adj, diffs)]
    return "\n".join(markdown.table((f"{reference} against", f"only {reference} / only it survive",
                                     "McNemar p (Holm)", f"rms δ difference [{level:.2%} CI] (both survive)",
                                     "verdict"), rows))


def ladder_report(ladder: dict) -> str:
    """Markdown of the module docstring."""

    rec = ladder["records"]
    lines = ["# The ladder at the design point", "",
             f"{rec['episodes']} × {rec['duration_s']:g} s episodes a law, seeds {rec['seed']} to "
             f"{rec['seed'] + rec['episodes'] - 1} (the protocol's {rec['seed_range']} range), q̄ = "
             f"{PROTOCOL.design_margin} × q̄_F, von Kármán σ_w = 1 m/s, limited actuator (12 deg, 1200 deg/s), "
             f"accelerometer noise {PROTOCOL.sensor_noise} m/s² for the laws on the sensors observation. Model-based "
             "laws designed once on the nominal model and frozen; rms per m/s over the surviving episodes, with a "
             "normal 95 % interval over them; \"linearised\": the sampled small-signal loop's stationary rms δ.", ""]
    cells = [(r["controller"], f"{r['mach']:g}", f"{r['survival_rate']:.1%}",
              f"{_fmt(r['td_rms_delta_deg_per_mps'])} [{_fmt(r['td_rms_delta_ci_low'])}, "
              f"{_fmt(r['td_rms_delta_ci_high'])}]", _fmt(r["td_rms_delta_rate_deg_s_per_mps"]),
              _fmt(r["lin_rms_delta_deg_per_mps"]), _fmt(r["flutter_mode_damping"], ".3f"),
              f"{_fmt(100 * r['limit_fraction'] if r['limit_fraction'] is not None else None, '.2f')}%")
             for r in ladder["rows"]]
    lines += markdown.table(("law", "Mach", "survival", "rms δ (deg/(m/s)) [95 % CI]", "rms δ̇ (deg/s/(m/s))",
                             "linearised rms δ", "flutter-mode ζ", "at a limit"), cells)
    for mach in sorted({r["mach"] for r in ladder["rows"]}, reverse=True):
        rows = [r for r in ladder["rows"] if r["mach"] == mach]
        res = {"episodes": ladder["episodes"]}
        lines += ["", f"## Mach {mach:g}: paired ranking (every pair)", "", paired_table(res, rows)]
        ref = against_reference(ladder, mach)
        if ref:
            lines += ["", f"## Mach {mach:g}: {REFERENCE} against every law", "", ref]
    return "\n".join(lines) + "\n"
