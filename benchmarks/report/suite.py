"""The benchmark report: headline table, report.md and its figures (from results.json only)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from benchmarks.measure.statistics import holm, kaplan_meier, mcnemar_exact, paired_difference
from benchmarks.report.figures import all_figures
from benchmarks.report.format import episode_key
from benchmarks.report.format import fmt as _fmt
from benchmarks.report.format import margin as _margin
from flutter_env.aeroelastic import published
from flutter_env.evaluation.protocol import DESIGN_CONDITION as DESIGN
from flutter_env.records import markdown
from flutter_env.records.files import write_text


def design_rows(results: dict) -> tuple[list[dict], dict]:
    """Rows at the design condition (Mach 0.9, 1.5 q̄_F, the first gust intensity), or the
    nearest the grid has."""
    g = results["grid"]
    mach = DESIGN["mach"] if DESIGN["mach"] in g["machs"] else g["machs"][0]
    ratio = min(g["qbar_ratios"], key=lambda r: abs(r - DESIGN["qbar_ratio"]))
    gust = g["gust_intensities"][0]
    rows = [r for r in results["rows"]
            if r["mach"] == mach and r["qbar_ratio"] == ratio and r["gust_intensity_m_s"] == gust]
    return rows, {"mach": mach, "qbar_ratio": ratio, "gust": gust}


def headline(results: dict) -> str:
    rows, cond = design_rows(results)
    lines = [f"Design condition: Mach {cond['mach']}, q̄ = {cond['qbar_ratio']} × q̄_F, von Kármán σ_w = "
             f"{cond['gust']} m/s, {results['grid']['actuator']} actuator, {results['grid']['episodes']} episodes × "
             f"{results['grid']['duration']:g} s (common gust records)", ""]
    cells = [(r["controller"], f"{r['survival_rate']:.0%}",
              f"{_fmt(r['td_rms_delta_deg_per_mps'])} [{_fmt(r['td_rms_delta_ci_low'])}, "
              f"{_fmt(r['td_rms_delta_ci_high'])}]", _fmt(r["td_rms_delta_rate_deg_s_per_mps"]),
              _fmt(r["fd_rms_delta_deg_per_mps"]), _fmt(r["within_allowable"]), _fmt(r["limit_fraction"], ".2%"))
             for r in rows]
    lines += markdown.table(("controller", f"survival ({results['grid']['episodes']} × "
                             f"{results['grid']['duration']:g} s)", "rms δ (deg/(m/s)) [95 % CI]",
                             "rms δ̇ (deg/s/(m/s))", "freq.-domain rms δ", "within allowable", "at a limit"), cells)
    lines += ["", "Stability at the same condition: the linearised sampled loop broken at the actuator command "
                  "(gain margins up and down, phase and delay margins, symmetric disk margin α), and the boundaries "
                  "in q̄/q̄_F with the design fixed: robust (6 dB both ways and 45 deg, MIL-F-9490D; and a 6 dB disk "
                  "margin), small-signal (closed-loop flutter) and survival.", ""]
    lines += markdown.table(("controller", "GM up (dB)", "GM down (dB)", "PM (deg)", "delay margin (ms)", "disk α",
                             "robust boundary 6 dB / 45°", "robust boundary, disk", "small-signal boundary",
                             "survival boundary", "max abs μ"), [_stability_cells(r) for r in rows])
    lines += _robust_notes(rows)
    if rows:
        a = rows[0]
        own = (abs(a["allowable_delta_deg_per_mps"] - published.ALLOWABLE_RMS_DELTA_DEG) < 1e-9
               and abs(a["allowable_delta_rate_deg_s_per_mps"] - published.ALLOWABLE_RMS_RATE_DEG_S) < 1e-9)
        how = ("the paper's own: the wing's control activity is the paper's within [0.8, 1.25]" if own else
               "the paper's 6.57 deg and 656.60 deg/s scaled by the wing's control activity")
        lines += ["", f"Allowable rms: δ {a['allowable_delta_deg_per_mps']:.4g} deg/(m/s), "
                      f"δ̇ {a['allowable_delta_rate_deg_s_per_mps']:.4g} deg/s/(m/s) ({how}).",
                  "", "Survival boundary (q̄ at which ≥ "
                      f"{results.get('protocol', {}).get('boundary_level', 0.5):.0%} of "
                      f"{results['grid']['boundary_episodes']} × {results['grid']['boundary_duration']:g} s episodes "
                      "survive, Wilson 95 % lower bound), the same for every law, read from the survival curve over a "
                      f"q̄ ladder of step {results['grid'].get('boundary_step', 0.05):g} refined around the crossing. "
                      "Small-signal boundary (closed-loop flutter q̄): no limit active, design fixed (the LQR laws' "
                      "continuous loop, the others' linearised sampled loop)."]
    return "\n".join(lines)


def _robust(r: dict, kind: str) -> str:
    """A robust boundary's cell: the ratio, or "not met at the design point" where the loop
    already misses the requirement there (its shortfall in the table's notes)."""
    ratio, status = r.get(f"robust_{kind}_boundary_ratio"), r.get(f"robust_{kind}_status") or ""
    return "not met at the design point" if ratio is None and status.startswith("not met") else _fmt(ratio, ".3g")


def _robust_notes(rows: list[dict]) -> list[str]:
    """What each law's loop misses at the design point, where it misses the 6 dB / 45° requirement there."""
    notes = [f"{r['controller']}: {r['robust_mil_status'].removeprefix('not met at the design point: ')}"
             for r in rows if (r.get("robust_mil_status") or "").startswith("not met")]
    return ["", "Robust boundary 6 dB / 45° (MIL-F-9490D), read from the design point up with the design fixed; "
                "where the loop misses it at the design point already, it misses there: " + "; ".join(notes) + "."
            ] if notes else []


def _stability_cells(r: dict) -> list[str]:
    """A design-condition row's margins and boundaries (:func:`headline`'s second table)."""
    fl = _fmt(r["survival_boundary_ratio"], ".3g") if r["survival_boundary_found"] else (
        f"> {_fmt(r['survival_boundary_ceiling_ratio'], '.3g')} (ceiling)" if r["survival_boundary_found"] is False
        else "–")
    stable = r["closed_loop_max_abs_eig"] is not None and r["closed_loop_max_abs_eig"] < 1.0
    keys = (("gain_margin_up_db", ""), ("gain_margin_down_db", "-"), ("phase_margin_deg", ""), ("delay_margin_ms", ""))
    cells = [r["controller"]] + [_margin(r.get(k), stable, sign) for k, sign in keys]
    cells += [_fmt(r.get("disk_margin_alpha"), ".3f")]
    cells += [_robust(r, "mil"), _robust(r, "disk"), _fmt(r.get("small_signal_boundary_ratio"), ".3g")]
    return cells + [fl, _fmt(r["closed_loop_max_abs_eig"], ".5f")]


def paired_table(results: dict, rows: list[dict], alpha: float = 0.05) -> str:
    """The laws of ``rows`` (one condition) ranked by survival, then rms δ, with each law's
    Kaplan–Meier median time to failure; then **every pair** of them (a family fixed by the
    laws evaluated, not by their order): exact McNemar on the common records, Holm's
    correction over all pairs, and the paired bootstrap interval of the rms δ difference over
    episodes both survive at the Bonferroni level 1 − α/m for the m pairs (the same family-wise
    error as the survival tests)."""

    eps = results.get("episodes", {})
    data = {}
    for r in rows:
        e = eps.get(episode_key(r["controller"], r["mach"], r["qbar_ratio"], r["gust_intensity_m_s"]))
        if e is not None:
            data[r["controller"]] = e
    if len(data) < 2:
        return "(fewer than two laws with per-episode data)"
    rank = sorted(data, key=lambda c: (-float(np.mean(data[c]["survived"])), _rms_mean(data[c]),
                                       -_mean_time(data[c])))
    table = []
    for i, c in enumerate(rank):
        d = data[c]
        surv = np.array(d["survived"], bool)
        t = np.array([d["duration_s"] if ft is None else ft for ft in d["failure_time_s"]])
        med = kaplan_meier(t, ~surv, d["duration_s"])["median_time_to_failure_s"]
        table.append([f"{i + 1}", c, f"{surv.mean():.0%} ({surv.sum()}/{surv.size})",
                      _fmt(med, ".3g") if med is not None else f"> {d['duration_s']:g}"])
    pairs = [(a, b) for i, a in enumerate(rank) for b in rank[i + 1:]]
    tests = [mcnemar_exact(np.array(data[a]["survived"], bool), np.array(data[b]["survived"], bool))
             for a, b in pairs]
    adj = holm([t["p_value"] for t in tests])
    level = 1.0 - alpha / len(pairs)
    out = []
    for (a, b), tt, p in zip(pairs, tests, adj):
        diff = paired_difference(_rms(data[a]), _rms(data[b]), confidence=level)
        out.append((f"{a} vs {b}", f"{tt['only_a']} / {tt['only_b']}", f"{tt['p_value']:.3g} ({p:.3g})",
                    *pair_verdict(tt, p, diff, alpha)))
    return "\n".join(markdown.table(("rank", "controller", "survival", "KM median time to failure (s)"), table)
                     + ["", f"Every pair ({len(pairs)}): exact McNemar with Holm's correction over the {len(pairs)}; "
                        f"rms δ interval at {level:.2%} (Bonferroni over the {len(pairs)})", ""]
                     + markdown.table(("pair", "only first / only second survive", "McNemar p (Holm)",
                                       f"rms δ difference [{level:.2%} CI] over both-survive episodes", "verdict"),
                                      out))


def pair_verdict(test: dict, p_holm: float, diff: dict, alpha: float = 0.05) -> tuple[str, str]:
    """(the rms δ difference with its interval, the verdict) of a paired comparison: survival
    first (Holm-corrected McNemar), then rms δ where the interval excludes 0."""
    lo, hi = diff["ci95"]
    surv = ("survives more often" if p_holm < alpha and test["difference"] > 0 else
            "survives less often" if p_holm < alpha else "tie on survival")
    rms = "" if lo is None else ("; lower rms δ" if hi < 0 else "; higher rms δ" if lo > 0 else "; tie on rms δ")
    ci = "–" if lo is None else f"{diff['mean_difference']:+.3g} [{lo:+.3g}, {hi:+.3g}] ({diff['pairs']} pairs)"
    return ci, surv + rms


def _rms(d: dict) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in d["rms_delta_deg_per_mps"]], dtype=float)


def _mean_time(d: dict) -> float:
    """Mean time to failure, the survivors counted at the episode's end (ranks laws that all fail)."""
    return float(np.mean([d["duration_s"] if t is None else t for t in d["failure_time_s"]]))


def _rms_mean(d: dict) -> float:
    v = _rms(d)
    return float(np.nanmean(v)) if np.isfinite(v).any() else math.inf


def design_ranking(results: dict) -> str:
    rows, cond = design_rows(results)
    head = (f"Mach {cond['mach']}, q̄ = {cond['qbar_ratio']} × q̄_F, σ_w = {cond['gust']} m/s, "
            f"{results['grid']['episodes']} × {results['grid']['duration']:g} s episodes on common gust records "
            f"(seeds {results['grid']['seed']} to {results['grid']['seed'] + results['grid']['episodes'] - 1}). "
            "Ranked by survival, then mean rms δ of the surviving episodes, then mean time to failure (for "
            "reading only). Every pair of the laws evaluated is compared on the same records (a family fixed "
            "before the data): exact McNemar on survival with Holm's correction over all pairs, and a paired "
            "bootstrap interval (over episodes) of the rms δ difference over the episodes both survive at the "
            "Bonferroni level for the same pairs; a difference is significant where the corrected p < 0.05 or "
            "the interval excludes 0, a tie otherwise.")
    return head + "\n\n" + paired_table(results, rows)


def write_report(results: dict, out: str | Path) -> str:
    """Write report.md (and figures); return the headline table (also printed by the CLI)."""
    out = Path(out)
    head = headline(results)
    figs = all_figures(results, out)
    g = results["grid"]
    lines = ["# flutter_env benchmark", "",
             f"The wing is `{g['wing']}`" + (", the paper's wing reconstructed by the project to its published "
                                            "numbers (the paper's structural data are not available; its card "
                                            "lists what it meets and misses)." if g["wing"] == "newsom" else "."),
             "",
             "## Headline", "", head, "",
             "## Boundaries (q̄ / q̄_F)", ""] + boundary_table(results)
    lines += ["", "## Paired comparisons at the design condition", "", design_ranking(results)]
    cells = [(r["controller"], r["mach"], r["qbar_ratio"], r["gust_intensity_m_s"], f"{r['survival_rate']:.0%}",
              _fmt(r["td_rms_delta_deg_per_mps"]), _fmt(r["td_rms_delta_rate_deg_s_per_mps"]),
              _fmt(r["fd_rms_delta_deg_per_mps"]), _fmt(r["within_allowable"])) for r in results["rows"]]
    lines += ["", "## Every cell", ""] + markdown.table(
        ("controller", "Mach", "q̄/q̄_F", "σ_w", "survival", "rms δ", "rms δ̇", "fd rms δ", "within allowable"), cells)
    lines += ["", f"Grid: controllers {', '.join(g['controllers'])}; Mach {g['machs']}; q̄ ratios "
              f"{g['qbar_ratios']}; gusts {g['gust_intensities']} m/s; seed {g['seed']}. Schema of results.csv: "
              "`results.json` → `columns`.", "",
              "## Figures", ""] + [f"![{n}]({n})" for n in figs]
    write_text(out / "report.md", "\n".join(lines) + "\n")
    return head


def boundary_table(results: dict) -> list[str]:
    """Each law's survival boundary, its bracket with the survival at its ends, where the curve
    is not monotone, and the small-signal boundary."""
    cells = []
    for b in results["boundaries"]:
        emp = b.get("empirical") or {}
        br = b.get("survival_boundary_bracket") or [None, None]
        cv = emp.get("curve") or {}
        at = dict(zip(cv.get("qbar_ratio", []), zip(cv.get("survival_rate", []), cv.get("ci_low", []),
                                                       cv.get("ci_high", []))))

        def _end(r, at=at):
            if r is None or r not in at:
                return "–"
            v, lo, hi = at[r]
            return f"{v:.0%} [{lo:.2f}, {hi:.2f}]"

        nm = "; ".join(f"{x['kind']} ({', '.join(f'{v:g}' for v in x['qbar_ratios'])})" if "qbar_ratios" in x else
                       f"{x['kind']} ({x['count']} pairs)" for x in emp.get("non_monotone", [])) or "monotone"
        top = ("" if b.get("survival_boundary_found") else
               f" (> top of ladder {_fmt(b.get('survival_boundary_ceiling_ratio'), '.3g')})")
        cells.append((b["controller"], b["mach"], f"{_fmt(b.get('survival_boundary_ratio'), '.3g')}{top}",
                      f"[{_fmt(br[0], '.3g')}, {_fmt(br[1], '.3g')}]", f"{_end(br[0])} → {_end(br[1])}", nm,
                      _fmt(b.get("small_signal_boundary_ratio"), ".3g"),
                      (b.get("small_signal") or {}).get("method", "")))
    return markdown.table(("controller", "Mach", "survival boundary", "bracket",
                           "survival at the bracket's ends [95 % CI]", "not monotone", "small-signal boundary",
                           "small-signal method"), cells)
