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


def _margin(x, stable: bool, sign: str = "") -> str:
    """A margin: '∞' where a stable loop has no crossover, '–' where the loop is unstable."""
    if x is None:
        return f"{sign}∞" if stable else "–"
    return _fmt(x, ".3g")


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
             "within allowable | at a limit |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        ci = f"[{_fmt(r['td_rms_delta_ci_low'])}, {_fmt(r['td_rms_delta_ci_high'])}]"
        lines.append(f"| {r['controller']} | {r['survival_rate']:.0%} | {_fmt(r['td_rms_delta_deg_per_mps'])} {ci} | "
                     f"{_fmt(r['td_rms_delta_rate_deg_s_per_mps'])} | {_fmt(r['fd_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['within_allowable'])} | {_fmt(r['limit_fraction'], '.2%')} |")
    lines += ["", "Stability at the same condition: the linearised sampled loop broken at the actuator command "
                  "(gain margins up and down, phase and delay margins, symmetric disk margin α), and the boundaries "
                  "in q̄/q̄_F with the design fixed: robust (6 dB both ways and 45 deg, MIL-F-9490D; and a 6 dB disk "
                  "margin), small-signal (closed-loop flutter) and survival.", "",
              "| controller | GM up (dB) | GM down (dB) | PM (deg) | delay margin (ms) | disk α | robust boundary "
              "6 dB / 45° | robust boundary, disk | small-signal boundary | survival boundary | max abs μ |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        fl = _fmt(r["survival_boundary_ratio"], ".3g") if r["survival_boundary_found"] else (
            f"> {_fmt(r['survival_boundary_ceiling_ratio'], '.3g')} (ceiling)" if r["survival_boundary_found"] is False
            else "–")
        stable = r["closed_loop_max_abs_eig"] is not None and r["closed_loop_max_abs_eig"] < 1.0
        keys = (("gain_margin_up_db", ""), ("gain_margin_down_db", "-"), ("phase_margin_deg", ""),
                ("delay_margin_ms", ""))
        cells = [_margin(r.get(k), stable, sign) for k, sign in keys]
        cells += [_fmt(r.get("disk_margin_alpha"), ".3f")]
        cells += [_fmt(r.get(k), ".3g") for k in ("robust_mil_boundary_ratio", "robust_disk_boundary_ratio",
                                                  "small_signal_boundary_ratio")]
        cells += [fl, _fmt(r["closed_loop_max_abs_eig"], ".5f")]
        lines.append(f"| {r['controller']} | " + " | ".join(cells) + " |")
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


def paired_table(results: dict, rows: list[dict], alpha: float = 0.05) -> str:
    """The laws of ``rows`` (one condition) ranked by survival, then rms δ; each against the
    next in the ranking: exact McNemar on the common records (Holm-corrected over the pairs),
    the paired bootstrap interval of the rms δ difference over episodes both survive, and each
    law's Kaplan–Meier median time to failure."""
    from benchmarks.statistics import holm, kaplan_meier, mcnemar_exact, paired_difference
    from benchmarks.suite import episode_key

    eps = results.get("episodes", {})
    data = {}
    for r in rows:
        e = eps.get(episode_key(r["controller"], r["mach"], r["qbar_ratio"], r["gust_m_s"]))
        if e is not None:
            data[r["controller"]] = e
    if len(data) < 2:
        return "(fewer than two laws with per-episode data)"
    rank = sorted(data, key=lambda c: (-float(np.mean(data[c]["survived"])), _rms_mean(data[c]),
                                       -_mean_time(data[c])))
    pairs = list(zip(rank[:-1], rank[1:]))
    tests = [mcnemar_exact(np.array(data[a]["survived"], bool), np.array(data[b]["survived"], bool))
             for a, b in pairs]
    adj = holm([t["p_value"] for t in tests])
    lines = ["| rank | controller | survival | KM median time to failure (s) | "
             "vs next: only this / only next survive | McNemar p (Holm) | "
             "rms δ difference [95 % CI] over both-survive episodes | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for i, c in enumerate(rank):
        d = data[c]
        surv = np.array(d["survived"], bool)
        t = np.array([d["duration_s"] if ft is None else ft for ft in d["failure_time_s"]])
        km = kaplan_meier(t, ~surv, d["duration_s"])
        med = km["median_time_to_failure_s"]
        cells = [f"{i + 1}", c, f"{surv.mean():.0%} ({surv.sum()}/{surv.size})",
                 _fmt(med, ".3g") if med is not None else f"> {d['duration_s']:g}"]
        if i < len(pairs):
            tt, p = tests[i], adj[i]
            nxt = data[rank[i + 1]]
            diff = paired_difference(_rms(d), _rms(nxt))
            ci = diff["ci95"]
            rms_sig = ci[0] is not None and (ci[0] > 0 or ci[1] < 0)
            verdict = ("survives more often" if p < alpha and tt["difference"] > 0 else
                       "tie on survival" + ("; lower rms δ" if rms_sig and ci[1] < 0 else
                                            "; higher rms δ" if rms_sig else "; tie on rms δ"))
            cells += [f"{tt['only_a']} / {tt['only_b']}", f"{tt['p_value']:.3g} ({p:.3g})",
                      (f"{diff['mean_difference']:+.3g} [{ci[0]:+.3g}, {ci[1]:+.3g}] ({diff['pairs']} pairs)"
                       if ci[0] is not None else "–"), verdict]
        else:
            cells += ["", "", "", ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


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
            "Ranked by survival, then mean rms δ of the surviving episodes, then mean time to failure. Each "
            "law is compared with the next below it on the same records: exact McNemar on survival (Holm's "
            "correction over the pairs), and a paired bootstrap 95 % interval (over episodes) of the rms δ "
            "difference over the episodes both survive; a difference is significant where the corrected "
            "p < 0.05 or the interval excludes 0, a tie otherwise.")
    return head + "\n\n" + paired_table(results, rows)


def _by_law(results: dict, mach: float, bounds: list[dict]):
    """(index, law, its boundary record at ``mach``) for each law of the grid that has one."""
    for i, c in enumerate(results["grid"]["controllers"]):
        b = next((x for x in bounds if x["controller"] == c and x["mach"] == mach), None)
        if b is not None:
            yield i, c, b


def _curve_plot(results: dict, out: Path, plt, save_figure) -> list[str]:
    """Survival against q̄ ratio per law (Wilson 95 % band), one panel per Mach number."""
    bounds = results["boundaries"]
    machs = sorted({b["mach"] for b in bounds})
    if not machs:
        return []
    fig, axes = plt.subplots(1, len(machs), figsize=(6.4 * len(machs) + 2.0, 4.6), squeeze=False, sharey=True)
    for k, mach in enumerate(machs):
        ax = axes[0, k]
        for i, c, b in _by_law(results, mach, bounds):
            cv = b.get("empirical", {}).get("curve")
            if not cv:
                continue
            col, ls = _style(i)
            ax.plot(cv["qbar_ratio"], cv["survival_rate"], ls, color=col, lw=1.2, label=c)
            ax.fill_between(cv["qbar_ratio"], cv["ci_low"], cv["ci_high"], color=col, alpha=0.12, lw=0)
        lvl = results.get("protocol", {}).get("boundary_level", 0.5)
        ax.axhline(lvl, color="k", lw=0.7, ls=":", label=f"level {lvl:g} (lower bound)")
        ax.axvline(1.0, color="0.5", lw=0.6)
        ax.set_xlabel("q̄ / open-loop flutter q̄")
        ax.set_title(f"Mach {mach}: survival of {results['grid']['boundary_episodes']} × "
                     f"{results['grid']['boundary_duration']:g} s episodes (Wilson 95 % band)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("survival rate")
    axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return [save_figure(fig, out / "survival_curves.png").name]


def _style(i: int) -> tuple[str, str]:
    """Colour and line style of the i-th law: ten colours, then the same dashed (20 laws apart)."""
    return f"C{i % 10}", ("-", "--", ":")[min(i // 10, 2)]


def _margin_plot(results: dict, out: Path, plt, save_figure) -> list[str]:
    """Gain margins (up, down) and phase margin at the command against q̄ per law, one column per
    Mach number, with the 6 dB and 45 deg requirements."""
    bounds = [b for b in results["boundaries"] if b.get("margins")]
    machs = sorted({b["mach"] for b in bounds})
    if not machs:
        return []
    fig, axes = plt.subplots(3, len(machs), figsize=(6.0 * len(machs) + 2.0, 9.0), squeeze=False, sharex=True)
    for k, mach in enumerate(machs):
        for i, c, b in _by_law(results, mach, bounds):
            m = b["margins"]
            col, ls = _style(i)
            for row, key in enumerate(("gain_margin_up_db", "gain_margin_down_db", "phase_margin_deg")):
                y = [np.nan if v is None else v for v in m[key]]
                axes[row, k].plot(m["qbar_ratio"], y, ls, color=col, lw=1.1, label=c)
        for row, (ref, lab) in enumerate(((6.0, "GM up (dB)"), (-6.0, "GM down (dB)"), (45.0, "PM (deg)"))):
            ax = axes[row, k]
            ax.axhline(ref, color="k", lw=0.8, ls=":")
            ax.axvline(1.0, color="0.5", lw=0.6)
            ax.grid(alpha=0.3)
            if k == 0:
                ax.set_ylabel(lab)
        axes[0, k].set_title(f"Mach {mach}: loop at the actuator command, design fixed", fontsize=9)
        axes[2, k].set_xlabel("q̄ / open-loop flutter q̄")
    axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return [save_figure(fig, out / "margins.png").name]


def _nyquist_plot(results: dict, out: Path, plt, save_figure) -> list[str]:
    """Each law's loop L(e^{iω dt}) at the design condition near -1, with the 6 dB / 45 deg region."""
    ny = results.get("nyquist") or {}
    if not ny:
        return []
    fig, ax = plt.subplots(figsize=(7.4, 6.0))
    for i, c in enumerate(results["grid"]["controllers"]):
        if c in ny:
            col, ls = _style(i)
            ax.plot(ny[c]["re"], ny[c]["im"], ls, color=col, lw=1.0, label=c)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.6)
    ph = np.radians(np.linspace(180 - 45, 180 + 45, 50))
    ax.plot(np.cos(ph), np.sin(ph), color="k", lw=1.5, label="45 deg on |L| = 1")
    ax.plot([-2.0, -0.5], [0, 0], "k", lw=2.5, alpha=0.4, label="6 dB: -2 to -0.5")
    ax.plot([-1], [0], "k+", ms=10)
    ax.set_xlim(-3, 1.5)
    ax.set_ylim(-2.5, 2.5)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("Re L")
    ax.set_ylabel("Im L")
    ax.set_title("Nyquist at the design condition (loop at the command)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.tight_layout()
    return [save_figure(fig, out / "nyquist.png").name]


def _plots(results: dict, out: Path) -> list[str]:
    from flutter_env.plots import pyplot, save_figure

    plt = pyplot()
    g = results["grid"]
    names = _curve_plot(results, out, plt, save_figure)
    names += _margin_plot(results, out, plt, save_figure)
    names += _nyquist_plot(results, out, plt, save_figure)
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
             "## Boundaries (q̄ / q̄_F)", "",
             "| controller | Mach | survival boundary | bracket | survival at the bracket's ends [95 % CI] | "
             "not monotone | small-signal boundary | small-signal method |", "|---|---|---|---|---|---|---|---|"]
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
        lines.append(f"| {b['controller']} | {b['mach']} | {_fmt(b.get('survival_boundary_ratio'), '.3g')}{top} | "
                     f"[{_fmt(br[0], '.3g')}, {_fmt(br[1], '.3g')}] | {_end(br[0])} → {_end(br[1])} | {nm} | "
                     f"{_fmt(b.get('small_signal_boundary_ratio'), '.3g')} | "
                     f"{(b.get('small_signal') or {}).get('method', '')} |")
    lines += ["", "## Paired comparisons at the design condition", "", design_ranking(results)]
    lines += ["", "## Every cell", "", "| controller | Mach | q̄/q̄_F | σ_w | survival | rms δ | rms δ̇ | fd rms δ | "
              "within allowable |", "|---|---|---|---|---|---|---|---|---|"]
    for r in results["rows"]:
        lines.append(f"| {r['controller']} | {r['mach']} | {r['qbar_ratio']} | {r['gust_m_s']} | "
                     f"{r['survival_rate']:.0%} | {_fmt(r['td_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['td_rms_delta_rate_deg_s_per_mps'])} | {_fmt(r['fd_rms_delta_deg_per_mps'])} | "
                     f"{_fmt(r['within_allowable'])} |")
    lines += ["", f"Grid: controllers {', '.join(g['controllers'])}; Mach {g['machs']}; q̄ ratios {g['ratios']}; "
              f"gusts {g['gusts']} m/s; seed {g['seed']}. Schema of results.csv: `results.json` → `columns`.", "",
              "## Figures", ""] + [f"![{n}]({n})" for n in figs]
    write_text(out / "report.md", "\n".join(lines) + "\n")
    return head
