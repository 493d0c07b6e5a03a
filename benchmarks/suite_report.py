"""The benchmark report: headline table, report.md and its figures (from results.json only)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from benchmarks.suite import DESIGN
from flutter_env import published
from flutter_env.files import write_text


def _fmt(x, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return f"{x:{spec}}"


def design_rows(results: dict) -> tuple[list[dict], dict]:
    """Rows at the design condition (Mach 0.9, 1.5 q̄_F, the first gust intensity), or the
    nearest the grid has."""
    g = results["grid"]
    mach = DESIGN["mach"] if DESIGN["mach"] in g["machs"] else g["machs"][0]
    ratio = min(g["ratios"], key=lambda r: abs(r - DESIGN["qbar_ratio"]))
    gust = g["gusts"][0]
    rows = [r for r in results["rows"] if r["mach"] == mach and r["qbar_ratio"] == ratio and r["gust_m_s"] == gust]
    return rows, {"mach": mach, "qbar_ratio": ratio, "gust": gust}


def headline(results: dict) -> str:
    rows, cond = design_rows(results)
    lines = [f"Design condition: Mach {cond['mach']}, q̄ = {cond['qbar_ratio']} × q̄_F, von Kármán σ_w = "
             f"{cond['gust']} m/s, {results['grid']['actuator']} actuator, {results['grid']['episodes']} episodes × "
             f"{results['grid']['duration']:g} s (common gust records)", "",
             f"| controller | survival ({results['grid']['episodes']} × {results['grid']['duration']:g} s) | "
             "rms δ (deg/(m/s)) [95 % CI] | rms δ̇ (deg/s/(m/s)) | freq.-domain rms δ | "
             "within allowable | at a limit | survival boundary q̄/q̄_F | small-signal boundary | max abs μ |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ci = f"[{_fmt(r['td_rms_delta_ci_low'])}, {_fmt(r['td_rms_delta_ci_high'])}]"
        fl = _fmt(r["cl_flutter_qbar_ratio"], ".3g") if r["cl_flutter_found"] else (
            f"> {_fmt(r['cl_flutter_ceiling_ratio'], '.3g')} (ceiling)" if r["cl_flutter_found"] is False else "–")
        lines.append(f"| {r['controller']} | {r['survival_rate']:.0%} | {_fmt(r['td_rms_delta_deg_per_mps'])} {ci} | "
                     f"{_fmt(r['td_rms_rate_deg_s_per_mps'])} | {_fmt(r['fd_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['within_allowable'])} | {_fmt(r['limit_fraction'], '.2%')} | {fl} | "
                     f"{_fmt(r['cl_flutter_linearized_ratio'], '.3g')} | {_fmt(r['closed_loop_max_abs_eig'], '.5f')} |")
    if rows:
        a = rows[0]
        own = (abs(a["allowable_delta_deg_per_mps"] - published.ALLOWABLE_RMS_DELTA_DEG) < 1e-9
               and abs(a["allowable_rate_deg_s_per_mps"] - published.ALLOWABLE_RMS_RATE_DEG_S) < 1e-9)
        how = ("the paper's own: the wing's control activity is the paper's within [0.8, 1.25]" if own else
               "the paper's 6.57 deg and 656.60 deg/s scaled by the wing's control activity")
        lines += ["", f"Allowable rms: δ {a['allowable_delta_deg_per_mps']:.4g} deg/(m/s), "
                      f"δ̇ {a['allowable_rate_deg_s_per_mps']:.4g} deg/s/(m/s) ({how}).",
                  "", "Survival boundary, the same for every law: the largest q̄ ratio whose survival over "
                      f"{results['grid']['boundary_episodes']} × {results['grid']['boundary_duration']:g} s episodes "
                      "has a Wilson 95 % lower bound of at least "
                      f"{results.get('protocol', {}).get('boundary_level', 0.5):g} (bisection; bracket and interval "
                      "in the boundary table). Small-signal boundary: no limit active, gains fixed (the LQR laws' "
                      "continuous loop, the others' linearised sampled loop)."]
    return "\n".join(lines)


def _plots(results: dict, out: Path) -> list[str]:
    from flutter_env.plots import pyplot, save_figure

    plt = pyplot()
    g = results["grid"]
    names = []
    ctrls = g["controllers"]
    dur = g.get("duration", None)
    for mach in g["machs"]:
        gusts = list(g["gusts"])
        fig, axes = plt.subplots(2, len(gusts), figsize=(5.2 * len(gusts) + 2.2, 7.0), sharex=True, squeeze=False)
        for col, gust in enumerate(gusts):
            a1, a2 = axes[0, col], axes[1, col]
            rows_here = [r for r in results["rows"] if r["mach"] == mach and r["gust_m_s"] == gust]
            for i, c in enumerate(ctrls):
                rs = sorted((r for r in rows_here if r["controller"] == c), key=lambda r: r["qbar_ratio"])
                x = [r["qbar_ratio"] for r in rs]
                a1.plot(x, [r["td_rms_delta_deg_per_mps"] if r["td_rms_delta_deg_per_mps"] is not None else np.nan
                            for r in rs], "o-", color=f"C{i}", label=c, ms=4)
                a2.plot(x, [r["survival_rate"] for r in rs], "o-", color=f"C{i}", label=c, ms=4)
            if rows_here:  # this panel's own condition's allowable
                a1.axhline(rows_here[0]["allowable_delta_deg_per_mps"], color="r", ls="--", lw=0.8,
                           label="allowable rms δ")
            a1.set_ylabel("rms δ (deg per m/s), surviving episodes only")
            ep = f"{rows_here[0]['episodes']} × {rows_here[0]['duration_s']:g} s" if rows_here else (dur or "")
            a1.set_title(f"Mach {mach}, σ_w = {gust} m/s, {g['actuator']} actuator", fontsize=10)
            a1.grid(alpha=0.3)
            a2.set_ylabel(f"survival ({ep} episodes)")
            a2.set_xlabel("q̄ / open-loop flutter q̄")
            a2.set_ylim(-0.05, 1.05)
            a2.grid(alpha=0.3)
        axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        fig.tight_layout()
        names.append(save_figure(fig, out / f"rms_survival_M{mach:g}.png").name)
    hist = results["histories"]
    if hist:
        from scipy.signal import welch

        fig, axes = plt.subplots(len(hist), 1, figsize=(7.0, 1.6 * len(hist) + 0.8), sharex=True, squeeze=False)
        fig2, (p1, p2) = plt.subplots(2, 1, figsize=(6.6, 6.6), sharex=True)
        lim_deg = _position_limit_deg(g)
        d_max = max([float(np.max(np.abs(np.degrees(h["history"]["delta_rad"])), initial=0.0))
                     for h in hist.values()] + [lim_deg]) * 1.1 or 1.0
        t_max = max(float(np.max(np.abs(h["history"]["tip_m"]), initial=0.0)) for h in hist.values()) * 1.1e3 or 1.0
        for i, (c, h) in enumerate(hist.items()):
            H = h["history"]
            t = np.arange(len(H["delta_rad"])) * H["dt"]
            d = np.degrees(np.asarray(H["delta_rad"]))
            ax = axes[i, 0]
            ax.plot(t, d, color=f"C{i}", lw=0.7, label="δ")
            if lim_deg:
                for sgn in (1, -1):
                    ax.axhline(sgn * lim_deg, color="r", lw=0.6, ls="--", label="position limit" if sgn > 0 else None)
            ax.set_ylim(-d_max, d_max)
            ax.set_ylabel("δ (deg)", fontsize=7)
            ax2 = ax.twinx()
            ax2.plot(t, 1e3 * np.asarray(H["tip_m"]), color="0.5", lw=0.5, label="tip deflection (mm, right)")
            ax2.set_ylim(-t_max, t_max)
            ax2.set_ylabel("tip (mm)", fontsize=7, color="0.4")
            ax.set_title(f"{c}{'' if h['survived'] else ' (diverged)'}", fontsize=8, loc="left")
            if i == 0:
                h1, l1 = ax.get_legend_handles_labels()
                h2, l2 = ax2.get_legend_handles_labels()
                ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="upper right", ncol=3)
            if len(d) > 512 and np.std(d) > 0:  # the open loop commands nothing
                fs = 1.0 / H["dt"]
                seg = min(1024, len(d) - 1)
                f, P = welch(d, fs=fs, nperseg=seg)
                fr, Pr = welch(np.diff(d) * fs, fs=fs, nperseg=seg)
                om = 2 * math.pi * f
                p1.semilogy(om, P / (2 * math.pi), color=f"C{i}", label=c)
                p2.semilogy(2 * math.pi * fr, Pr / (2 * math.pi), color=f"C{i}", label=c)
        axes[-1, 0].set_xlabel("time (s)")
        fig.suptitle("Every law on the same gust record (design condition)", fontsize=10)
        names.append(save_figure(fig, out / "time_histories.png").name)
        p1.set_ylabel("δ PSD (deg² per rad/s)")
        p2.set_ylabel("δ̇ PSD ((deg/s)² per rad/s)")
        p2.set_xlabel("ω (rad/s)")
        p1.set_xlim(0, 600)
        p1.legend(fontsize=7)
        p1.set_title("δ and δ̇ PSDs (Welch, 10 s record, design condition)", fontsize=10)
        for a in (p1, p2):
            a.grid(alpha=0.3, which="both")
        names.append(save_figure(fig2, out / "psd.png").name)
        fig3, ax = plt.subplots(figsize=(6.4, 5.0))
        for i, (c, h) in enumerate(hist.items()):
            e = np.array(h["continuous_equivalent_eigenvalues"])
            if e.size:
                sel = (e[:, 1] >= 0) & (e[:, 0] > -150)
                ax.scatter(e[sel, 0], e[sel, 1], s=14, color=f"C{i}", label=c, marker="ox+sdv"[i % 6])
        ax.axvline(0, color="r", lw=0.8)
        ax.set_xlabel("real part (1/s)")
        ax.set_ylabel("imaginary part (rad/s)")
        d = DESIGN
        ax.set_title("Closed-loop eigenvalues, linearised sampled loops (s = ln μ / dt)\n"
                     f"Mach {d['mach']}, q̄ = {d['qbar_ratio']} × q̄_F (design condition)", fontsize=10)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        names.append(save_figure(fig3, out / "eigenvalues.png").name)
    return names


def _position_limit_deg(grid: dict) -> float:
    """The environment's position limit (deg) for the grid's wing and actuator at its nominal Mach."""
    from flutter_env.config import EnvConfig
    from flutter_env.envs.dynamics import actuator_limits

    cfg = EnvConfig(wing=grid["wing"], actuator=grid.get("actuator") or "limited", mach=DESIGN["mach"])
    return math.degrees(actuator_limits(cfg, cfg.wing.model(DESIGN["mach"]))[0])


def write_report(results: dict, out: str | Path) -> str:
    """Write report.md (and figures); return the headline table (also printed by the CLI)."""
    out = Path(out)
    head = headline(results)
    figs = _plots(results, out)
    g = results["grid"]
    lines = ["# flutter_env benchmark", "",
             f"The wing is `{g['wing']}`" + (", the paper's wing reconstructed by the project to its published "
                                            "numbers (the paper's structural data are not available; its card "
                                            "lists what it meets and misses)." if g["wing"] == "newsom" else "."),
             "",
             "## Headline", "", head, "",
             "## Boundaries (closed-loop flutter q̄ / q̄_F)", "",
             "| controller | Mach | survival boundary | bracket | survival at the bracket's ends [95 % CI] | "
             "ceiling | small-signal boundary | small-signal method |", "|---|---|---|---|---|---|---|---|"]
    for b in results["boundaries"]:
        emp = b.get("empirical") or {}
        br = b.get("cl_flutter_bracket") or [None, None]

        def _end(e):
            return "–" if not e else (f"{e['survival_rate']:.0%} [{e['survival_ci95'][0]:.2f}, "
                                      f"{e['survival_ci95'][1]:.2f}]")

        lines.append(f"| {b['controller']} | {b['mach']} | {_fmt(b.get('cl_flutter_qbar_ratio'), '.3g')} | "
                     f"[{_fmt(br[0], '.3g')}, {_fmt(br[1], '.3g')}] | {_end(emp.get('passing'))} → "
                     f"{_end(emp.get('failing'))} | {_fmt(b.get('cl_flutter_ceiling_ratio'), '.3g')} | "
                     f"{_fmt(b.get('cl_flutter_linearized_ratio'), '.3g')} | "
                     f"{(b.get('small_signal') or {}).get('method', '')} |")
    lines += ["", "## Every cell", "", "| controller | Mach | q̄/q̄_F | σ_w | survival | rms δ | rms δ̇ | fd rms δ | "
              "within allowable |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        lines.append(f"| {r['controller']} | {r['mach']} | {r['qbar_ratio']} | {r['gust_m_s']} | "
                     f"{r['survival_rate']:.0%} | {_fmt(r['td_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['td_rms_rate_deg_s_per_mps'])} | {_fmt(r['fd_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['within_allowable'])} |")
    lines += ["", f"Grid: controllers {', '.join(g['controllers'])}; Mach {g['machs']}; q̄ ratios {g['ratios']}; "
              f"gusts {g['gusts']} m/s; seed {g['seed']}. Schema of results.csv: `results.json` → `columns`.", "",
              "## Figures", ""] + [f"![{n}]({n})" for n in figs]
    write_text(out / "report.md", "\n".join(lines) + "\n")
    return head
