"""Test split v4's design record (:mod:`benchmarks.studies.split_design`) as a table."""

from __future__ import annotations

from flutter_env.records import markdown


def split_design_table(rec: dict) -> str:
    """Markdown: each chosen condition with the reference laws' validation survival, the groups
    left out, and the power calculation."""
    laws = list(next(iter(rec["candidates"]))["validation_survival"])
    rows = [(c["name"], c["group"], "inside" if c["inside"] else "outside",
             *(f"{c['validation_survival'][law]:.0%}" for law in laws))
            for c in rec["candidates"] if c["name"] in rec["chosen"]]
    rows.sort(key=lambda r: rec["chosen"].index(r[0]))
    pw = rec["power"]
    eligible = sum(c["eligible"] for c in rec["candidates"])
    note = (f"{len(rec['candidates'])} candidates, {eligible} eligible (every reference law within "
            f"{rec['band'][0]:.0%}-{rec['band'][1]:.0%} of {rec['validation_episodes']} validation episodes from seed "
            f"{rec['validation_seed']}); groups without an eligible candidate: "
            f"{', '.join(rec['groups_without_eligible']) or 'none'}. Power: median discordant share "
            f"{pw['discordance_median']:.3f} over the chosen conditions' reference-law pairs; "
            f"{pw['episodes_needed']} episodes a condition detect a {pw['delta'] * 100:.0f}-point survival "
            f"difference at power "
            f"{pw['power']:.0%}, two-sided α {pw['alpha']:g} / {pw['tests']} (exact McNemar, normal approximation); "
            f"the split uses {pw['episodes_used']}. Record: `results/split-design/design.json`.")
    return "\n".join(markdown.table(("condition", "factor group", "training ranges",
                                     *(f"{law}, validation survival" for law in laws)), rows) + ["", note])
