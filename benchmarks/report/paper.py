"""The paper's study redone on a project wing: ``flutter-bench paper --out DIR``.

Writes ``report.md`` (with PNG figures) and ``report.json`` (every number) reproducing
Fig. 1 (planform), Fig. 2 (fit), Figs. 3–4 (open-loop root loci), Tables 1–3 (eigenvalues
at the design condition), Figs. 5–6 and 8–9 (closed-loop root loci, full and partial
state), Figs. 7 and 10 (δ, δ̇ PSDs), Figs. 11–12 (rms δ against R and Q), each beside the
paper's published numbers (:mod:`flutter_env.aeroelastic.published`).  Every comparison sentence is
generated from the numbers.

The design condition is 1.5 × the open-loop flutter q̄ (root locus of the rational fit)
at each Mach number, on the wing's density sweep at the match-point airspeed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from agents.controllers.linear import design_law, torsion_mode, weight_sweeps
from benchmarks.measure.evaluate import linear_metrics
from flutter_env.aeroelastic import published
from flutter_env.aeroelastic.calibration import published_roots, root_table
from flutter_env.aeroelastic.flutter import root_locus
from flutter_env.analysis.gust import VON_KARMAN_SCALE, GustSpec
from flutter_env.analysis.regulator import ActivityScale, activity_scale, closed_loop_locus
from flutter_env.analysis.spectral import default_band, output_psd
from flutter_env.records import markdown
from flutter_env.records.files import write_record, write_text
from flutter_env.records.plots import plot_fit, plot_output_psd, plot_planform, plot_root_locus, plot_sweeps


def _diff(ours: float, ref: float) -> str:
    return f"{100 * (ours / ref - 1):+.1f} %"


def compare(label: str, ours: float, ref: float, unit: str, fmt: str = ".4g") -> str:
    """One generated comparison row: label | paper | project | difference."""
    return markdown.row((label, f"{ref:{fmt}} {unit}", f"{ours:{fmt}} {unit}", _diff(ours, ref)))


def _eig_table(title: str, eigs: list[list[float]]) -> list[str]:
    rows = [(i + 1, f"{re:.4f}", f"{im:.4f}", f"{-re / math.hypot(re, im) if (re or im) else 1.0:.4f}")
            for i, (re, im) in enumerate(eigs)]
    return [f"**{title}**", ""] + markdown.table(("#", "real (1/s)", "imag (rad/s)", "ζ"), rows) + [""]


def build_report(wing, out: str | Path, machs: tuple[float, ...] = (0.9, 0.7), progress: bool = True) -> dict:
    from tqdm.auto import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    steps = 2 + 4 * len(machs) + 2
    bar = tqdm(total=steps, desc="paper report", disable=not progress)
    data: dict = {"wing": wing.name, "design_condition": "1.5 x open-loop flutter q̄ (root locus of the Roger fit), "
                  "density varied at the match-point airspeed U = M a", "mach": {}}
    figs: dict = {}
    md = [f"# The paper's study on wing `{wing.name}`", "",
          "The project does not have the paper's structural data: the wing below is built and calibrated by "
          "the project to the paper's published numbers (its card, `flutter-bench describe`, lists every target "
          "met and missed). Numbers differ from the paper's where the wing differs; each comparison below is "
          "generated from the computed numbers.", "",
          f"Design condition: {data['design_condition']}.", ""]
    if hasattr(wing, "planform"):
        figs["fig1"] = plot_planform(wing, out / "fig1_planform.png").name
    bar.update()
    models = {m: wing.model(m) for m in machs}
    m0 = models[machs[0]]
    figs["fig2"] = plot_fit(m0.tables, m0.fit, out / "fig2_fit.png", 0, min(1, m0.n_modes - 1)).name
    bar.update()
    rows = markdown.table(("quantity", "paper", "project", "difference"), [])
    for numbers, mach in zip(((3, 5, 8), (4, 6, 9)), machs):
        data["mach"][str(mach)] = _mach_study(models[mach], mach, numbers, mach == machs[0], out, figs, rows, bar)
    md += ["## Comparison with the published numbers", ""] + rows + [""]
    md += _activity_lines(data, machs) + _stability_lines(data) + _root_tables(data)
    md += _sweep_lines(data["mach"][str(machs[0])])
    md += ["", "## Figures", ""] + [f"**Fig. {k[3:]}**\n\n![{v}]({v})\n" for k, v in sorted(
        figs.items(), key=lambda kv: int(kv[0][3:]))]
    data["figures"] = figs
    write_record(out / "report.json", data, indent=2, default=float)
    write_text(out / "report.md", "\n".join(md) + "\n")
    bar.update(steps - bar.n)
    bar.close()
    data["markdown"] = "\n".join(md)
    return data


def _mach_study(m, mach: float, numbers: tuple[int, int, int], design: bool, out: Path, figs: dict, rows: list,
                bar) -> dict:
    """One Mach number: the open-loop root locus (Fig. ``numbers[0]``), the LQR laws and their
    closed-loop loci (Figs. ``numbers[1:]``), and at the ``design`` Mach the PSDs and weight
    sweeps (:func:`_design_study`); fills ``figs`` and the comparison ``rows``."""
    fig_ol, fig_full, fig_part = numbers
    fp = m.flutter()
    fpk = m.flutter("pk")
    d: dict = {"open_loop_flutter_qbar_pa": fp.qbar, "open_loop_flutter_omega_rad_s": fp.omega,
               "pk_flutter_qbar_pa": fpk.qbar, "lag_root": float(m.fit.betas[0])}
    qs = np.linspace(0.02, 1.75, 160) * fp.qbar
    e = root_locus(m.structure, m.fit, qs, **m.sweep_kwargs())
    figs[f"fig{fig_ol}"] = plot_root_locus(e, qs, out / f"fig{fig_ol}_open_loop_M{mach:g}.png",
                                           f"Open-loop q̄ root locus, Mach {mach:g}", fp.qbar, 450).name
    bar.update()
    if mach in published.FLUTTER_QBAR_RFA:
        rows.append(compare(f"open-loop flutter q̄, root locus, Mach {mach:g}", fp.qbar / 1e3,
                            published.FLUTTER_QBAR_RFA[mach] / 1e3, "kPa"))
        rows.append(compare(f"open-loop flutter ω, Mach {mach:g}", fp.omega, published.FLUTTER_OMEGA[mach], "rad/s"))
        rows.append(compare(f"open-loop flutter q̄, frequency domain (p-k), Mach {mach:g}", fpk.qbar / 1e3,
                            published.FLUTTER_QBAR_CONVENTIONAL[mach] / 1e3, "kPa"))
    scale = activity_scale(m)
    laws = {name: design_law(name, m) for name in ("lqr-full", "lqr-partial")}
    qd = laws["lqr-full"].qbar
    mets = {name: linear_metrics(m, law.gains, qd, scale) for name, law in laws.items()}
    bar.update()
    d["design_qbar_pa"] = qd
    d["activity_scale"] = {"delta": scale.delta, "rate": scale.rate}
    d["laws"] = {name: {**mets[name], "gains": law.gains[0].tolist()} for name, law in laws.items()}
    qcl = np.linspace(0.02, 1.0, 160) * max(published.CLOSED_LOOP_SEARCH_QBAR, 1.2 * qd)
    for name, fig in (("lqr-full", fig_full), ("lqr-partial", fig_part)):
        ecl = closed_loop_locus(m, laws[name].gains, qcl)
        mt = mets[name]
        title = (f"Closed-loop q̄ root locus, {'full' if name == 'lqr-full' else 'partial'}-state gains, "
                 f"Mach {mach:g}")
        figs[f"fig{fig}"] = plot_root_locus(ecl, qcl, out / f"fig{fig}_{name}_M{mach:g}.png", title,
                                            mt["closed_loop_flutter_qbar_pa"], 450).name
    bar.update()
    if design:
        _design_study(m, mach, laws, mets, qd, out, figs, rows, d)
    bar.update()
    return d


def _design_study(m, mach: float, laws: dict, mets: dict, qd: float, out: Path, figs: dict, rows: list,
                  d: dict) -> None:
    """At the design condition: the δ, δ̇ PSDs (Figs. 7, 10), the weight sweeps (Figs. 11, 12)
    and the rms and damping comparisons."""
    band = default_band(m.structure.natural_frequencies)
    ss = m.state_space(qd)
    g = GustSpec("von_karman", ss.velocity, 1.0, VON_KARMAN_SCALE, band)
    om = np.linspace(0.5, band, 1500)
    for name, fig in (("lqr-full", 7), ("lqr-partial", 10)):
        p = output_psd(ss, laws[name].gains, ["delta", "delta_rate"], g, om)
        figs[f"fig{fig}"] = plot_output_psd(
            om, {"δ (deg²/(rad/s))": p[0] * (180 / math.pi) ** 2,
                 "δ̇ ((deg/s)²/(rad/s))": p[1] * (180 / math.pi) ** 2},
            out / f"fig{fig}_psd_{name}.png",
            f"δ and δ̇ PSD, {name}, Mach {mach:g} design condition (σ_w = 1 m/s)", "PSD").name
    sw = weight_sweeps(m, ss)
    d["weight_sweeps"] = sw
    figs["fig11"], figs["fig12"] = plot_sweeps(sw, out / "fig11_rms_vs_R.png", out / "fig12_rms_vs_Q.png")
    ful, par = mets["lqr-full"], mets["lqr-partial"]
    rows += [compare("rms δ, full state Q = 0", ful["rms_delta_deg_per_mps"],
                     published.FULL_STATE_Q0["rms_delta_deg"], "deg/(m/s)"),
             compare("rms δ̇, full state Q = 0", ful["rms_delta_rate_deg_s_per_mps"],
                     published.FULL_STATE_Q0["rms_delta_rate_deg_s"], "deg/s/(m/s)"),
             compare("rms δ, partial state", par["rms_delta_deg_per_mps"],
                     published.PARTIAL_STATE["rms_delta_deg"], "deg/(m/s)"),
             compare("rms δ̇, partial state", par["rms_delta_rate_deg_s_per_mps"],
                     published.PARTIAL_STATE["rms_delta_rate_deg_s"], "deg/s/(m/s)"),
             compare("flutter-mode damping, full state", ful["flutter_mode_damping"],
                     published.FULL_STATE_Q0["flutter_damping"], ""),
             compare("flutter-mode damping, partial state", par["flutter_mode_damping"],
                     published.PARTIAL_STATE["flutter_damping"], "")]
    if sw["rms_delta_min"] is not None:
        rows.append(compare("minimum rms δ, torsion-weighted LQR (Fig. 12)", math.degrees(sw["rms_delta_min"]),
                            published.WEIGHTED_Q_SWEEP["rms_delta_deg"], "deg/(m/s)"))
    d["torsion_mode"] = torsion_mode(m)


def _activity_lines(data: dict, machs) -> list[str]:
    paper_scale = all(ActivityScale(**{k: data["mach"][str(mach)]["activity_scale"][k] for k in ("delta", "rate")},
                                    rms_delta_deg=0.0, rms_delta_rate_deg_s=0.0).is_paper_scale for mach in machs[:1])
    lo, hi = ActivityScale.PAPER_BAND
    return ["Control activity against the paper's: "
            + "; ".join(f"at Mach {mach} the partial-state rms δ is {data['mach'][str(mach)]['activity_scale']['delta']:.4g} "
                        f"× the paper's and δ̇ {data['mach'][str(mach)]['activity_scale']['rate']:.4g} ×"
                        for mach in data["mach"])
            + (f". Both Mach {machs[0]:g} ratios lie in [{lo:g}, {hi:g}]: the environment's default actuator limits are "
               "the paper's own 12 deg and 1200 deg/s and the benchmark's allowables its 6.57 deg and 656.60 deg/s "
               "per m/s, unscaled." if paper_scale else
               f". The ratios lie outside [{lo:g}, {hi:g}]: the environment's default actuator limits and the "
               "benchmark's allowable values are the paper's scaled by them."), ""]


def _stability_lines(data: dict) -> list[str]:
    rows = []
    for mach, d in data["mach"].items():
        for name, mt in d["laws"].items():
            qcl = mt["closed_loop_flutter_qbar_pa"]
            txt = (f"{qcl / 1e3:.4g} kPa" if qcl else
                   f"none below {mt['closed_loop_search_ceiling_pa'] / 1e3:.4g} kPa (search ceiling, 5 × open-loop)")
            ratio = (qcl or mt["closed_loop_search_ceiling_pa"]) / d["open_loop_flutter_qbar_pa"]
            rows.append((mach, name, f"{mt['closed_loop_max_real']:.4g}", f"{mt['flutter_mode_damping']:.4f}", txt,
                         f"{'≥ ' if not qcl else ''}{ratio:.3g}"))
    md = ["## Closed-loop stability with the gains fixed (Figs. 5, 6, 8, 9)", ""] + markdown.table(
        ("Mach", "law", "max real part at design (1/s)", "flutter-mode ζ", "closed-loop flutter q̄",
         "ratio to open loop"), rows) + [""]
    for mach, d in data["mach"].items():
        verdicts = []
        for name, mt in d["laws"].items():
            qcl = mt["closed_loop_flutter_qbar_pa"] or mt["closed_loop_search_ceiling_pa"]
            gain = qcl / d["open_loop_flutter_qbar_pa"] - 1
            verdicts.append(f"{name} raises the flutter q̄ by {'at least ' if not mt['closed_loop_flutter_qbar_pa'] else ''}"
                            f"{gain:.0%} ({'meets' if gain >= 0.5 else 'misses'} the paper's +50 % goal)")
        md.append(f"Mach {mach}: " + "; ".join(verdicts) + ".")
    md.append("")
    return md


def _root_tables(data: dict) -> list[str]:
    md = ["## Tables 1–3: eigenvalues at the design condition, root by root", "",
          "Each conjugate pair once; the paper's root and the wing's nearest partner (pairs chosen to minimise "
          "the total distance); '—' where one side has a lag pair and the other two real roots.", ""]
    titles = {1: "Table 1: open loop", 2: "Table 2: full-state LQR, Q = 0",
              3: "Table 3: partial-state (displacement gains zeroed)"}
    keys = {1: ("lqr-full", "open_loop_eigenvalues"), 2: ("lqr-full", "closed_loop_eigenvalues"),
            3: ("lqr-partial", "closed_loop_eigenvalues")}
    for mach, d in data["mach"].items():
        for t in (1, 2, 3):
            law, key = keys[t]
            eig = np.array([complex(a, b) for a, b in d["laws"][law][key]])
            md += [f"**{titles[t]}, Mach {mach} (q̄ = {d['design_qbar_pa'] / 1e3:.4g} kPa)**", ""]
            if float(mach) in published.TABLE1_COMPLEX:
                md += root_table(published_roots(t, float(mach)), eig) + [""]
            else:
                md += _eig_table(titles[t], d["laws"][law][key])
    return md


def _sweep_lines(m9: dict) -> list[str]:
    sw = m9["weight_sweeps"]
    md = ["## Weighted designs (Figs. 11, 12)", "",
          f"Weight on the displacement of mode {m9['torsion_mode'] + 1} (first torsion) only, in the project's "
          "modal normalisation (unit generalised mass); the gains depend on Q/R alone."]
    md.append(f"R sweep at Q = {sw['Q_fixed']:g}: the von Kármán curve "
              + (f"has its minimum at R = {sw['R_min']:.4g}" if sw["R_min"] is not None else "has no interior minimum")
              + f" (the paper: R = {published.WEIGHTED_R_SWEEP['R_min']:g} at Q = {published.WEIGHTED_R_SWEEP['Q']:g}); "
              + "the white-noise curve "
              + ("falls monotonically with R, as in the paper." if sw["white_R_monotone_decreasing"]
                 else "does not fall monotonically with R, unlike the paper."))
    md.append(f"Q sweep at R = {sw['R_fixed']:.4g}: "
              + (f"minimum rms δ {math.degrees(sw['rms_delta_min']):.4g} deg/(m/s) at Q = {sw['Q_min']:.4g}"
                 if sw["Q_min"] is not None else "no interior minimum")
              + f" (the paper: {published.WEIGHTED_Q_SWEEP['rms_delta_deg']} deg/(m/s) at Q = {published.WEIGHTED_Q_SWEEP['Q_min']:g}).")
    return md
