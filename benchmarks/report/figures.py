"""The suite report's figures, one function each (data in, PNG files out)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flutter_env.config import EnvConfig
from flutter_env.envs.dynamics import actuator_limits
from flutter_env.evaluation.protocol import DESIGN_CONDITION as DESIGN
from flutter_env.records.plots import pyplot, save_figure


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
    """Colour and line style of the i-th law: ten colours, then the same dashed, then dotted (no
    two of the first 30 laws alike)."""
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


def all_figures(results: dict, out: Path) -> list[str]:
    """Every figure of the report (one function each), their file names."""

    plt = pyplot()
    names = _curve_plot(results, out, plt, save_figure)
    names += _margin_plot(results, out, plt, save_figure)
    names += _nyquist_plot(results, out, plt, save_figure)
    names += _rms_survival_plots(results, out, plt, save_figure)
    if results["histories"]:
        names += _history_plots(results, out, plt, save_figure)
        names += _eigenvalue_plot(results, out, plt, save_figure)
    return names


def _rms_survival_plots(results: dict, out: Path, plt, save_figure) -> list[str]:
    """rms δ and survival against q̄ per law, one figure a Mach number, one column a gust."""
    g = results["grid"]
    ctrls = g["controllers"]
    names = []
    for mach in g["machs"]:
        gusts = list(g["gust_intensities"])
        fig, axes = plt.subplots(2, len(gusts), figsize=(5.2 * len(gusts) + 2.2, 7.0), sharex=True, squeeze=False)
        for col, gust in enumerate(gusts):
            a1, a2 = axes[0, col], axes[1, col]
            rows_here = [r for r in results["rows"] if r["mach"] == mach and r["gust_intensity_m_s"] == gust]
            for i, c in enumerate(ctrls):
                color, ls = _style(i)
                rs = sorted((r for r in rows_here if r["controller"] == c), key=lambda r: r["qbar_ratio"])
                x = [r["qbar_ratio"] for r in rs]
                a1.plot(x, [r["td_rms_delta_deg_per_mps"] if r["td_rms_delta_deg_per_mps"] is not None else np.nan
                            for r in rs], marker="o", ls=ls, color=color, label=c, ms=4)
                a2.plot(x, [r["survival_rate"] for r in rs], marker="o", ls=ls, color=color, label=c, ms=4)
            if rows_here:  # this panel's own condition's allowable
                a1.axhline(rows_here[0]["allowable_delta_deg_per_mps"], color="r", ls="--", lw=0.8,
                           label="allowable rms δ")
            a1.set_ylabel("rms δ (deg per m/s), surviving episodes only")
            ep = f"{rows_here[0]['episodes']} × {rows_here[0]['duration_s']:g} s" if rows_here else ""
            a1.set_title(f"Mach {mach}, σ_w = {gust} m/s, {g['actuator']} actuator", fontsize=10)
            a1.grid(alpha=0.3)
            a2.set_ylabel(f"survival ({ep} episodes)")
            a2.set_xlabel("q̄ / open-loop flutter q̄")
            a2.set_ylim(-0.05, 1.05)
            a2.grid(alpha=0.3)
        axes[0, -1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
        fig.tight_layout()
        names.append(save_figure(fig, out / f"rms_survival_M{mach:g}.png").name)
    return names


def _history_plots(results: dict, out: Path, plt, save_figure) -> list[str]:
    """Every law's δ and tip deflection on the same gust record, and their δ, δ̇ PSDs."""
    from scipy.signal import welch

    hist = results["histories"]
    fig, axes = plt.subplots(len(hist), 1, figsize=(7.0, 1.6 * len(hist) + 0.8), sharex=True, squeeze=False)
    fig2, (p1, p2) = plt.subplots(2, 1, figsize=(8.2, 6.6), sharex=True)
    lim_deg = _position_limit_deg(results["grid"])
    d_max = max([float(np.max(np.abs(np.degrees(h["history"]["delta_rad"])), initial=0.0))
                 for h in hist.values()] + [lim_deg]) * 1.1 or 1.0
    t_max = max(float(np.max(np.abs(h["history"]["tip_m"]), initial=0.0)) for h in hist.values()) * 1.1e3 or 1.0
    for i, (c, h) in enumerate(hist.items()):
        color, ls = _style(i)
        H = h["history"]
        t = np.arange(len(H["delta_rad"])) * H["dt"]
        d = np.degrees(np.asarray(H["delta_rad"]))
        ax = axes[i, 0]
        ax.plot(t, d, color=color, lw=0.7, label="δ")
        if lim_deg:
            for sgn in (1, -1):
                ax.axhline(sgn * lim_deg, color="r", lw=0.6, ls="--", label="position limit" if sgn > 0 else None)
        ax.set_ylim(-d_max, d_max)
        ax.set_ylabel("δ (deg)", fontsize=7)
        ax2 = ax.twinx()
        ax2.plot(t, 1e3 * np.asarray(H["tip_m"]), color="0.5", lw=0.5, label="tip deflection (mm, right)")
        ax2.set_ylim(-t_max, t_max)
        ax2.set_ylabel("tip (mm)", fontsize=7, color="0.4")
        # the law's name inside its panel, clear of the traces' titles
        ax.text(0.01, 0.96, f"{c}{'' if h['survived'] else ' (diverged)'}", transform=ax.transAxes, fontsize=7,
                va="top", ha="left", bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})
        if i == 0:
            h1, l1 = ax.get_legend_handles_labels()
            h2, l2 = ax2.get_legend_handles_labels()
            ax.legend(h1 + h2, l1 + l2, fontsize=6, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=3,
                      frameon=False)
        if len(d) > 512 and np.std(d) > 0:  # the open loop commands nothing
            fs = 1.0 / H["dt"]
            seg = min(1024, len(d) - 1)
            f, P = welch(d, fs=fs, nperseg=seg)
            fr, Pr = welch(np.diff(d) * fs, fs=fs, nperseg=seg)
            p1.semilogy(2 * math.pi * f, P / (2 * math.pi), color=color, ls=ls, label=c)
            p2.semilogy(2 * math.pi * fr, Pr / (2 * math.pi), color=color, ls=ls, label=c)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("Every law on the same gust record (design condition)", fontsize=10)
    fig.tight_layout()
    names = [save_figure(fig, out / "time_histories.png").name]
    p1.set_ylabel("δ PSD (deg² per rad/s)")
    p2.set_ylabel("δ̇ PSD ((deg/s)² per rad/s)")
    p2.set_xlabel("ω (rad/s)")
    p1.set_xlim(0, 600)
    p1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # outside the data
    p1.set_title("δ and δ̇ PSDs (Welch, 10 s record, design condition; identical laws share a trace)",
                 fontsize=9)
    for a in (p1, p2):
        a.grid(alpha=0.3, which="both")
    fig2.tight_layout()
    names.append(save_figure(fig2, out / "psd.png").name)
    return names


def _eigenvalue_plot(results: dict, out: Path, plt, save_figure) -> list[str]:
    """Each law's closed-loop eigenvalues (linearised sampled loop) at the design condition."""
    fig3, ax = plt.subplots(figsize=(7.6, 5.0))
    for i, (c, h) in enumerate(results["histories"].items()):
        e = np.array(h["continuous_equivalent_eigenvalues"])
        if e.size:
            sel = (e[:, 1] >= 0) & (e[:, 0] > -150)
            ax.scatter(e[sel, 0], e[sel, 1], s=14, color=_style(i)[0], label=c, marker="ox+sdv"[i % 6])
    ax.axvline(0, color="r", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    d = DESIGN
    ax.set_title("Closed-loop eigenvalues, linearised sampled loops (s = ln μ / dt)\n"
                 f"Mach {d['mach']}, q̄ = {d['qbar_ratio']} × q̄_F (design condition)", fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.grid(alpha=0.3)
    fig3.tight_layout()
    return [save_figure(fig3, out / "eigenvalues.png").name]


def _position_limit_deg(grid: dict) -> float:
    """The environment's position limit (deg) for the grid's wing and actuator at its nominal Mach."""

    cfg = EnvConfig(wing=grid["wing"], actuator=grid.get("actuator") or "limited", mach=DESIGN["mach"])
    return math.degrees(actuator_limits(cfg, cfg.wing.model(DESIGN["mach"]))[0])
