"""The verdict's report (:mod:`benchmarks.studies.verdict`): the aggregate over every test condition, the
per-condition tests, the performance profile; a sweep's report and a submission's card."""

from __future__ import annotations

from benchmarks.report.format import ci as _ci
from benchmarks.report.stability import margins_table
from flutter_env.records import markdown
from flutter_env.records.plots import pyplot, save_figure


def verdict_report(agg: dict, evaluations: dict) -> str:
    """Markdown: the aggregate table over every condition, P(improvement), the per-condition
    tests and table."""
    conds = agg["conditions"]
    lines = ["# The verdict on the test split", "",
             f"{len(conds)} conditions, all in every aggregate; {agg['episodes']} episodes a condition on common gust "
             f"records. Intervals: {agg['aggregation']['interval']}. IQM: {agg['aggregation']['iqm_trim']} trimmed. "
             "rms δ score: 1 - rms δ / the lowest seed-mean rms δ of any law surviving at the condition (-1: no "
             "surviving episode; 0 for all where no law survives).", ""]
    order = sorted(agg["laws"], key=lambda n: -agg["laws"][n]["survival_mean"]["value"])
    rows = [(n, e["kind"], e["seeds"], _ci(e["survival_mean"]), _ci(e["survival_iqm"]), _ci(e["score_mean"], False),
             f"{e['score_iqm']['value']:.3f}") for n in order for e in (agg["laws"][n],)]
    lines += markdown.table(("law", "kind", "seeds", "survival, mean [95 % CI]", "survival, IQM [95 % CI]",
                             "rms δ score, mean [95 % CI]", "rms δ score, IQM"), rows)
    lines += ["", "P(improvement) on survival, each family over each classical law (95 % CI):", ""]
    for fam, e in agg["families"].items():
        poi = e["probability_of_improvement"]
        lines.append(f"- {fam}: " + "; ".join(f"{c} {_ci(v, False)}" for c, v in poi.items()))
    lines += ["", "Survival per condition:", ""] + markdown.table(
        ["law"] + list(conds), [[n] + [f"{v:.0%}" for v in agg["laws"][n]["survival_per_condition"]] for n in order])
    lines += ["", "Per condition, each family against each classical law on common records (records where the "
                  "family survives more / less; exact sign test, Holm over all tests; wins/loses where corrected "
                  "p < 0.05):", ""]
    by = {}
    for t in agg["tests"]:
        by.setdefault((t["family"], t["classical"]), []).append(t)
    lines += markdown.table(["family", "classical"] + list(conds),
                            [[fam, c] + [f"{t['verdict']} {t['a_better']}/{t['b_better']} (p {t['p_holm']:.2g})"
                                         for t in ts] for (fam, c), ts in by.items()])
    won = sum(t["verdict"] == "wins" for t in agg["tests"])
    lost = sum(t["verdict"] == "loses" for t in agg["tests"])
    lines += ["", f"Of {len(agg['tests'])} family × classical × condition tests: {won} significant wins for the "
                  f"learned family, {lost} significant losses, {len(agg['tests']) - won - lost} ties."]
    return "\n".join(lines) + "\n"


def profile_figure(agg: dict, path) -> None:
    """The performance profile of each family's rms δ scores, the classical laws' mean scores marked."""

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for i, (fam, e) in enumerate(agg.get("families", {}).items()):
        ax.step(e["profile"]["thresholds"], e["profile"]["fraction"], where="post", color=f"C{i}", label=fam)
    for c, v in (agg.get("classical") or {}).items():
        x = v["score_mean"]["value"]
        ax.axvline(x, color="0.5", lw=0.8, ls="--")
        ax.text(x, 1.02, c, rotation=90, fontsize=7, va="bottom", ha="center")
    ax.set_xlabel("rms δ score τ (1 - rms δ / the best surviving law's)")
    ax.set_ylabel("fraction of seeds × conditions with score > τ")
    ax.set_ylim(0, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Performance profile on the test split (every condition)", fontsize=10)
    save_figure(fig, path)


def sweep_report(agg: dict, evaluations: dict) -> str:
    """Markdown: the verdict (:func:`verdict_report`) and each family's median seed."""

    lines = [verdict_report(agg, evaluations).rstrip("\n")]
    if agg.get("median_seed"):
        lines += ["", "Median seed of each family by its validation score (train-split evaluations only):", ""]
        lines += [f"- {fam}: {m['run']}" for fam, m in agg["median_seed"].items()]
    return "\n".join(lines) + "\n"


def card_markdown(card: dict, evaluations: dict, gain_grid_db, delay_grid_steps) -> str:
    """The card as Markdown: the verdict beside the shipped laws, then the margins (the
    empirical ones read over ``gain_grid_db`` and ``delay_grid_steps``)."""
    r = card["records"]
    head = [f"# Submission card: {card['name']}", "",
            f"Law `{card['law']}` on the `{card['observation']}` observation, frozen as submitted. Records: "
            f"{r['path']} version {r['version']}, seeds from {r['seed']} ({r['seed_range']} range); command: "
            f"`{card['command']}`. A submitted law is one frozen design at every Mach number (a file law: the same "
            "matrices), where the registered model-based laws are designed once per Mach number on its nominal "
            "model; it is listed as a family of one seed, its intervals over the records only.", ""]
    return "\n".join(head + [sweep_report(card["verdict"], evaluations).rstrip("\n"), "", "## Loop margins", "",
                             margins_table(card["margins"], card["protocol"], gain_grid_db, delay_grid_steps)]) + "\n"
