"""The wing's card: a readable summary of planform, mesh, modes and flutter points, with
figures when a folder is given."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flutter_env.aeroelastic import published
from flutter_env.aeroelastic.calibration import compare_with_paper, design_point, published_roots, residual_table
from flutter_env.aeroelastic.flutter import root_locus
from flutter_env.analysis.regulator import ActivityScale, activity_scale, q0_design
from flutter_env.analysis.spectral import rms_eq17, rms_tabulated_inputs
from flutter_env.records import markdown
from flutter_env.records.files import write_record, write_text
from flutter_env.records.plots import plot_fit, plot_paper_roots, plot_planform, plot_root_locus


def describe_wing(wing, out: str | Path | None = None) -> dict:
    """Card (dict with a ``markdown`` entry) of a wing; with ``out``, also card.md,
    card.json, planform.png and one root-locus PNG per Mach number."""

    lines = [f"# Wing `{wing.name}`", ""]
    desc = getattr(wing, "description", "")
    if desc:
        lines += [desc, ""]
    card: dict = {"wing": wing.name}
    models = {mach: wing.model(mach) for mach in wing.machs}
    _planform_section(wing, card, lines)
    _modes_section(wing.structure(), card, lines)
    _flutter_section(models, card, lines)
    _fit_section(wing, models, card, lines)
    if wing.n_lags == 1 and wing.modal_outputs():
        lines += _input_sensitivity(models)
        _activity_section(models, card, lines)
    points = _paper_section(wing, card, lines)
    if out is not None:
        figs = _figures(wing, models, points, Path(out))
        lines += ["## Figures", ""] + [f"![{n}]({n})" for n in figs] + [""]
        card["figures"] = figs
    card["markdown"] = "\n".join(lines)
    if out is not None:
        write_text(Path(out) / "card.md", card["markdown"])
        write_record(Path(out) / "card.json", {k: v for k, v in card.items() if k != "markdown"}, indent=2,
                     default=float)
    return card


def _planform_section(wing, card: dict, lines: list[str]) -> None:
    if not hasattr(wing, "planform"):
        return
    pf = wing.planform
    mesh = wing.mesh
    card.update({"semispan_m": pf.semispan, "root_chord_m": pf.root_chord, "tip_chord_m": pf.tip_chord,
                 "le_sweep_deg": math.degrees(pf.le_sweep), "aspect_ratio": pf.aspect_ratio,
                 "ea_sweep_deg": math.degrees(wing.ea_sweep), "b_ref_m": wing.reference_semichord,
                 "boxes": mesh.n, "boxes_on_control_surface": mesh.n_surface,
                 "max_box_aspect_ratio": float(mesh.aspect_ratios().max()),
                 "speed_of_sound_m_s": wing.speed_of_sound})
    lines += ["## Planform and mesh", "",
              f"- semispan {pf.semispan:.4g} m, root chord {pf.root_chord:.4g} m, tip chord {pf.tip_chord:.4g} m",
              f"- leading-edge sweep {math.degrees(pf.le_sweep):.1f} deg, aspect ratio {pf.aspect_ratio:.2f}, "
              f"elastic-axis sweep {math.degrees(wing.ea_sweep):.1f} deg",
              f"- reference semichord b = {wing.reference_semichord:.4g} m",
              f"- {mesh.n} doublet-lattice boxes ({_strip_counts(mesh)}), "
              f"{mesh.n_surface} on the control surface (hinge at {wing.hinge_fraction:.0%} chord), "
              f"largest box aspect ratio {mesh.aspect_ratios().max():.2f}", ""]


def _modes_section(st, card: dict, lines: list[str]) -> None:
    f = st.natural_frequencies / (2 * math.pi)
    card["frequencies_hz"] = f.tolist()
    card["labels"] = list(st.labels)
    rows = [(i + 1, f"{fi:.3f}", f"{2 * math.pi * fi:.2f}", st.labels[i] if i < len(st.labels) else "")
            for i, fi in enumerate(f)]
    lines += ["## Natural modes", ""] + markdown.table(("mode", "frequency (Hz)", "ω (rad/s)", "kind"), rows)


def _flutter_section(models: dict, card: dict, lines: list[str]) -> None:
    card["flutter"] = []
    rows = []
    for mach, m in models.items():
        for method in ("rfa", "pk"):
            fp = m.flutter(method)
            card["flutter"].append({"mach": mach, **fp.as_dict()})
            rows.append((f"{mach:g}", method, f"{fp.qbar / 1e3:.4g}", f"{fp.omega:.4g}", f"{fp.k_reduced:.4g}",
                         f"{fp.velocity:.4g}", f"{fp.density:.4g}"))
    lines += ["", "## Open-loop flutter", ""] + markdown.table(
        ("Mach", "method", "q̄ (kPa)", "ω (rad/s)", "k", "U (m/s)", "ρ (kg/m³)"), rows)


def _fit_section(wing, models: dict, card: dict, lines: list[str]) -> None:
    lag_mach = float(getattr(wing, "lag_mach", 0.0) or 0.0)
    lag_text = (f"one lag root for every Mach number, β = k_F at Mach {lag_mach:g}" if lag_mach
                else "one lag per Mach number")
    card["fit"] = []
    rows = []
    for mach, m in models.items():
        n = m.n_modes
        err = m.fit.max_error
        card["fit"].append({"mach": mach, "betas": m.fit.betas.tolist(), "max_error_per_element": err.tolist()})
        k = m.tables.k_reduced
        data = m.tables.full()
        model = m.fit.evaluate(1j * k)
        scale = np.abs(data).max(axis=0)
        band = k <= 0.4
        err_band = (np.abs(model - data)[band].max(axis=0) / np.where(scale > 0, scale, 1.0))
        card["fit"][-1]["max_error_k_le_0.4"] = err_band.tolist()
        b = ", ".join(f"{x:.4f}" for x in m.fit.betas)
        for label, e in (("all tabulated k", err), ("k ≤ 0.4", err_band)):
            rows.append((f"{mach:g}", b, label, f"{e[:, :n].max():.1%}", f"{e[:, n].max():.1%}",
                         f"{e[:, n + 1].max():.1%}"))
    lines += ["", f"## Rational fit (Roger, {lag_text})", ""] + markdown.table(
        ("Mach", "β", "k range", "worst element error, motion", "control", "gust"), rows)
    lines += ["", "(error: max over the k range of |fit - table| / max over all k of |table|, per element; "
              "the fit's rows are weighted toward the k range of the modes where the wing says so)", "",
              "The control and gust columns' errors do not enter the state space: the paper's form keeps only "
              "their k = 0 terms (fitted exactly, behind the lag root) and neglects the forces from the "
              "derivatives of δ and w_g. The rms control activity with the tabulated columns instead (a "
              "sensitivity, `flutter_env.analysis.spectral.rms_tabulated_inputs`):", ""]


def _activity_section(models: dict, card: dict, lines: list[str]) -> None:
    lo, hi = ActivityScale.PAPER_BAND
    lines += ["## Control activity against the paper's (the environment's default limits)", "",
              "The paper's allowable rms values (6.57 deg, 656.60 deg/s per m/s) and actuator limits (12 deg, "
              "1200 deg/s at the 1.83 m/s sizing gust) hold for the paper's wing. The ratio of this wing's "
              "partial-state LQR rms per unit von Kármán gust at 1.5 × q̄_F to the paper's (4.95 deg, "
              f"275.9 deg/s) decides them: where both ratios lie in [{lo:g}, {hi:g}] the environment's default "
              "limits (limits='auto') and the benchmark's allowables are the paper's own; elsewhere the paper's "
              "scaled by the ratios (limits='scaled' always scales).", ""]
    card["activity_scale"] = []
    rows = []
    for mach, m in models.items():
        sc = activity_scale(m)
        card["activity_scale"].append({"mach": mach, "delta": sc.delta, "rate": sc.rate,
                                       "rms_delta_deg": sc.rms_delta_deg,
                                       "rms_delta_rate_deg_s": sc.rms_delta_rate_deg_s})
        rows.append((f"{mach:g}", f"{sc.rms_delta_deg:.4g}", f"{sc.rms_delta_rate_deg_s:.4g}", f"{sc.delta:.4g}",
                     f"{sc.rate:.4g}", f"{published.POSITION_LIMIT_DEG * sc.applied[0]:.4g}",
                     f"{published.RATE_LIMIT_DEG_S * sc.applied[1]:.4g}",
                     f"{sc.allowable_delta_deg:.4g} deg, {sc.allowable_delta_rate_deg_s:.4g} deg/s"))
    lines += markdown.table(("Mach", "rms δ (deg/(m/s))", "rms δ̇ (deg/s/(m/s))", "scale δ", "scale δ̇",
                             "default position limit (deg)", "default rate limit (deg/s)", "allowable rms δ, δ̇"),
                            rows) + [""]


def _paper_section(wing, card: dict, lines: list[str]) -> dict:
    """The paper's targets against the wing (those that declare them); returns the design points."""
    if not getattr(wing, "paper_targets", False):
        return {}
    points = {mach: design_point(wing, mach) for mach in (0.9, 0.7)}
    rows = compare_with_paper(wing, points=points)
    met = [r for r in rows if r.met is not None]
    card["paper_targets"] = [r.as_dict() for r in rows]
    lines += ["## Against the paper's published numbers", "",
              f"{sum(r.met for r in met)} of {len(met)} targets met (calibration targets of "
              "`scripts/calibrate_newsom.py`; roots paired by role: flutter root first, then by frequency; "
              "real roots sorted). Design point 1.5 × the wing's own root-locus flutter q̄.", ""]
    lines += residual_table(rows) + [""]
    return points


def _figures(wing, models: dict, points: dict, out: Path) -> list[str]:
    """planform.png, fit.png, one root locus per Mach number and the paper's roots; their names."""
    figs = []
    if hasattr(wing, "planform"):
        figs.append(plot_planform(wing, out / "planform.png").name)
    m_last = models[wing.machs[-1]]
    figs.append(plot_fit(m_last.tables, m_last.fit, out / "fit.png", row=0, col=min(1, m_last.n_modes - 1)).name)
    for mach, m in models.items():
        fp = m.flutter("rfa")
        qs = np.linspace(0.02, 1.6, 200) * fp.qbar
        e = root_locus(m.structure, m.fit, qs, **m.sweep_kwargs())
        figs.append(plot_root_locus(e, qs, out / f"root_locus_M{mach:g}.png",
                                    f"{wing.name}, open loop, Mach {mach:g}", fp.qbar).name)
    if points:
        panels = {}
        for mach, p in points.items():
            panels[f"Table 1 (open loop), Mach {mach:g}"] = (published_roots(1, mach), p.open_loop)
            panels[f"Table 3 (partial state), Mach {mach:g}"] = (published_roots(3, mach), p.partial_loop)
        figs.append(plot_paper_roots(panels, out / "paper_roots.png").name)
    return figs


def _strip_counts(mesh) -> str:
    """'14 strips x 7 + 2 strips x 10': boxes per strip, grouped."""
    per = np.bincount(mesh.strip)
    groups: dict[int, int] = {}
    for c in per:
        groups[int(c)] = groups.get(int(c), 0) + 1
    return " + ".join(f"{n} strips x {c}" for c, n in sorted(groups.items()))


def _input_sensitivity(models: dict) -> list[str]:
    """Rows: rms δ, δ̇ per m/s of both Q = 0 laws at 1.5 × q̄_F, the paper's input form
    against the tabulated control and gust columns."""

    rows = []
    for mach, m in models.items():
        q = published.DESIGN_MARGIN * m.flutter().qbar
        law = q0_design(m, published.DESIGN_MARGIN)
        for name, gain in (("full state", law.full), ("partial state", law.partial)):
            a = rms_eq17(law.ss, gain, ["delta", "delta_rate"], law.gust, law.band).rms
            b = rms_tabulated_inputs(m, gain, q, law.gust, law.band)
            d, r = math.degrees(b["rms_delta"]), math.degrees(b["rms_delta_rate"])
            rows.append((f"{mach:g}", name, f"{math.degrees(a[0]):.4g} deg",
                         f"{d:.4g} deg ({100 * (d / math.degrees(a[0]) - 1):+.0f} %)",
                         f"{math.degrees(a[1]):.4g} deg/s",
                         f"{r:.4g} deg/s ({100 * (r / math.degrees(a[1]) - 1):+.0f} %)"))
    return markdown.table(("Mach", "law", "rms δ, paper's form", "tabulated columns", "rms δ̇, paper's form",
                           "tabulated columns"), rows) + [""]
