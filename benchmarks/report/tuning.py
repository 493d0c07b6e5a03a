"""The tuning budget's report (:mod:`benchmarks.running.budget`): one row per learned family and task
and per classical law."""

from __future__ import annotations

from pathlib import Path

from flutter_env.records import markdown


def _chosen(values: dict | None) -> str:
    if not values:
        return "–"
    return ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in values.items())


def tuning_table(rec: dict) -> str:
    """Markdown: side, what was tuned, candidates, CPU-hours, records and the chosen values."""
    rows = []
    for name, v in rec["learned"].items():
        r = v["records"]
        c = v["chosen"] or {}
        rows.append(("learned", name, f"{v['candidates']} ({v['complete']} complete, {v['pruned']} pruned, "
                     f"{v['failed']} failed)", f"{v['cpu_hours']:.2f} of {v['declared_cpu_hours']:g}",
                     f"{r['episodes']} × {r['duration_s']:g} s from seed {r['seed']} ({r['seed_range']}) per rung",
                     f"trial {c.get('trial', '–')}: {_chosen(c.get('params'))}; selection survival "
                     f"{c.get('survival_rate', 0):.3f}" if c else "no trial completed"))
    for law, v in rec["classical"].items():
        r = v["records"]
        cpu = "–" if v["cpu_hours"] is None else f"{v['cpu_hours']:.2f}"
        rows.append(("classical", law, str(v["candidates"]), cpu,
                     f"{r['episodes']} × {r['duration_s']:g} s from seed {r['seed']} ({r['seed_range']}) per "
                     "candidate and Mach number",
                     "; ".join(f"Mach {m}: {_chosen(p)}" for m, p in v["chosen"].items())))
    ck = rec["check"]
    at_least = ck["every_learned_family_at_least_the_classical_side"]
    total = "–" if ck["classical_cpu_hours"] is None else f"{ck['classical_cpu_hours']:.2f}"
    note = (f"Classical side in all: {total} CPU-h; learned budgets declared: "
            f"{', '.join(f'{b:g}' for b in ck['learned_declared_cpu_hours'])} CPU-h each "
            f"(equal: {'yes' if ck['learned_budgets_equal'] else 'no'}); every learned family spent at least the "
            f"classical side: {'–' if at_least is None else ('yes' if at_least else 'no')}.")
    sel = rec.get("selection")
    if sel and sel["trials_compared"]:
        r, s = sel["rule"], sel["survival"]
        p = "–" if sel["sign_test_p"] is None else f"{sel['sign_test_p']:.2g}"
        note += (f" Selection checks ({len(sel['searches'])} searches, {sel['trials_compared']} trials whose selected "
                 f"checkpoint is not the final one, fresh validation records): selected better / worse / tied by the "
                 f"selection's rule (survival, then rms δ) {r['better']} / {r['worse']} / {r['ties']} (sign test "
                 f"p {p}); on survival alone {s['better']} / {s['worse']} / {s['ties']}.")
    pr = rec.get("pruning")
    if pr:
        same = [Path(k).name for k, v in pr.items() if not v["changed"]]
        moved = [f"{Path(k).name} (from trial {v['changed'][0]}; {v['unchanged']} kept)" for k, v in pr.items()
                 if v["changed"]]
        bad = sum(len(v["unreproduced"]) for v in pr.values())
        note += (f" Pruning replayed from the records ({bad} recorded decisions not reproduced): today's rung-keyed "
                 f"pruner decides as recorded in {', '.join(same) or 'none'}; it would differ in "
                 f"{', '.join(moved) or 'none'}.")
    return "\n".join(markdown.table(("side", "tuned", "candidates", "CPU-hours", "records", "chosen"), rows)
                     + ["", note])
