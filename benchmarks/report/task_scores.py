"""The tasks' reference scores as Markdown (:mod:`benchmarks.studies.task_scores`): one table per task."""

from __future__ import annotations

from flutter_env.records import markdown


def tasks_report(res: dict) -> str:
    """Markdown: one table per task."""
    lines = ["# Task reference scores", "",
             ("Each task as registered (10-s episodes, its draws)" if "duration_s" not in res else
              f"Each task as registered but for its time limit ({res['duration_s']:g}-s episodes; its draws)")
             + f", {res['episodes']} episodes a law, copy i seeded "
             f"{res['seed']} + i (reporting records); laws designed once at the task's nominal condition and frozen. "
             "Survival with its Wilson 95 % interval over the records; rms δ over the surviving episodes. "
             f"Command: `{res['command']}`.", ""]
    for t in res["tasks"]:
        f = t["flutter"]
        lines += [f"## {t['id']} ({t['tier']})", "", t["summary"] + ".", "",
                  f"Open-loop flutter: q̄_F = {f['qbar_pa']:.6g} Pa, U_F = {f['velocity_m_s']:.4g} m/s, "
                  f"{f['frequency_hz']:.3g} Hz (k = {f['k_reduced']:.3g}): the plant's, through its rational fit."
                  + (f" The p-k method on the same aerodynamic tables: q̄_F = {f['pk_qbar_pa']:.6g} Pa, "
                     f"{f['pk_frequency_hz']:.3g} Hz, so the plant's q̄_F is off by {100 * f['fit_qbar_error']:+.1f} % "
                     f"and its frequency by {100 * f['fit_frequency_error']:+.1f} %." if "pk_qbar_pa" in f else ""), ""]
        header = ("law", "survival [95 % CI]", "rms δ (deg per m/s)", "mean return", "role",
                  f"against {t['best_classical']} on the same records: only this / only it survives, McNemar p (Holm)")
        lines += markdown.table(header, [_law_cells(t, name, r) for name, r in t["laws"].items()]) + [""]
    return "\n".join(lines)


def _law_cells(t: dict, name: str, r: dict) -> tuple:
    """One law's row of a task's table in :func:`report`."""
    if "not_applicable" in r:
        return (name, f"not applicable: {r['not_applicable']}", "", "", "", "")
    role = "best classical" if name == t["best_classical"] else "learned (PPO)" if name == t["learned"] else ""
    c = t.get("paired", {}).get(name)
    vs = "–" if c is None else f"{c['only_a']} / {c['only_b']}, {c['p_value']:.2g} ({c['p_holm']:.2g}): {c['verdict']}"
    ci = r["survival_ci95"]
    rms = "–" if r["rms_delta_deg_per_mps"] is None else f"{r['rms_delta_deg_per_mps']:.3f}"
    return (name, f"{r['survival_rate']:.0%} [{ci[0]:.0%}, {ci[1]:.0%}]", rms, f"{r['mean_return']:.1f}", role, vs)
