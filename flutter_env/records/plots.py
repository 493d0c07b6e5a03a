"""Figures a person would rather look at than read: planform and mesh, mode shapes,
root loci, fit quality.  Matplotlib with the Agg backend; every function writes a PNG
atomically and returns its path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flutter_env.analysis.gust import dryden_psd
from flutter_env.records.files import atomic_write


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path: str | Path) -> Path:
    """Write a figure to ``path`` via a temporary file and rename (never half-written)."""
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png"), ".png.tmp")
    pyplot().close(fig)
    return Path(path)


def plot_planform(wing, path: str | Path) -> Path:
    """The paper's Fig. 1: planform, doublet-lattice boxes, control surface, elastic axis,
    and the first mode shapes as contours of z."""
    plt = pyplot()
    mesh = wing.mesh
    nm = min(wing.modes.n, 5)
    fig, axes = plt.subplots(1, 1 + nm, figsize=(3.2 * (1 + nm), 4.6), sharey=True)
    ax = axes[0]
    for c, on in zip(mesh.corners, mesh.on_surface):
        poly = np.vstack([c[:, :2], c[:1, :2]])
        ax.fill(poly[:, 1], poly[:, 0], color="tab:orange" if on else "white", ec="0.4", lw=0.5)
    pf = wing.planform
    ys = np.array([0.0, pf.semispan])
    ax.plot(ys, pf.x_at(ys, wing.ea_fraction), "b--", lw=1.2, label="elastic axis")
    ax.set_title(f"{wing.name}: {mesh.n} boxes, {mesh.n_surface} on the surface", fontsize=9)
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m), aft")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=7)
    yy, ff = np.meshgrid(np.linspace(0, pf.semispan, 60), np.linspace(0, 1, 25))
    xx = pf.x_at(yy, ff)
    z, _ = wing.modes.evaluate(xx.ravel(), yy.ravel())
    for i in range(nm):
        a = axes[i + 1]
        zi = z[i].reshape(xx.shape)
        lim = np.max(np.abs(zi)) or 1.0
        a.contourf(yy, xx, zi, levels=21, cmap="RdBu_r", vmin=-lim, vmax=lim)
        a.contour(yy, xx, zi, levels=[0.0], colors="k", linewidths=0.8)
        a.set_title(f"mode {i + 1}: {wing.modes.frequencies_hz[i]:.2f} Hz\n{wing.modes.labels[i]}", fontsize=9)
        a.set_aspect("equal")
        a.set_xlabel("y (m)")
    return save_figure(fig, path)


def plot_root_locus(eigs: np.ndarray, qbars: np.ndarray, path: str | Path, title: str,
                    flutter_qbar: float | None = None, imag_max: float | None = None) -> Path:
    """Dynamic-pressure root locus (the paper's Figs. 3–6, 8–9): eigenvalues in the upper
    half plane coloured by q̄ (kPa)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    e = np.asarray(eigs)
    qq = np.repeat(np.asarray(qbars)[:, None], e.shape[1], axis=1)
    up = e.imag >= -1e-9
    sc = ax.scatter(e.real[up], e.imag[up], c=qq[up] / 1e3, s=4, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="dynamic pressure q̄ (kPa)")
    ax.scatter(e[0].real[e[0].imag >= 0], e[0].imag[e[0].imag >= 0], marker="x", c="k", s=25, label="lowest q̄")
    ax.axvline(0.0, color="r", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    if imag_max:
        ax.set_ylim(-5, imag_max)
    t = title if flutter_qbar is None else f"{title}\nflutter q̄ = {flutter_qbar / 1e3:.3f} kPa"
    ax.set_title(t, fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_fit(tables, fit, path: str | Path, row: int = 0, col: int = 1) -> Path:
    """The paper's Fig. 2: tabulated Q(ik) of one element against the Roger fit."""
    plt = pyplot()
    k = np.asarray(tables.k_reduced)
    data = tables.full()[:, row, col]
    kk = np.linspace(0, k[-1], 200)
    model = fit.evaluate(1j * kk)[:, row, col]
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    ax.plot(data.real, data.imag, "o", label="doublet lattice" if tables.method == "dlm" else tables.method)
    ax.plot(model.real, model.imag, "-", label=f"Roger fit, β = {', '.join(f'{b:.3f}' for b in fit.betas)}")
    for kv, d in zip(k, data):
        ax.annotate(f"{kv:g}", (d.real, d.imag), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel(f"Re Q[{row + 1},{col + 1}]")
    ax.set_ylabel(f"Im Q[{row + 1},{col + 1}]")
    ax.set_title(f"Aerodynamic curve fit, Mach {tables.mach:g} (labels: k)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_gust_filter(spec, f, path: str | Path) -> Path:
    """Exact von Kármán PSD against the fitted forming filter's |H|² (and Dryden), with the
    ratio over the rms band."""

    plt = pyplot()
    om = np.logspace(-3, math.log10(spec.band * 3), 800)
    exact = spec.psd(om)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 6.2), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    a1.loglog(om, exact, "k-", lw=2, label="von Kármán, exact")
    a1.loglog(om, f.psd(om), "C1--", label=f"fitted filter, order {f.order}")
    a1.loglog(om, dryden_psd(om, spec.velocity, spec.gust_intensity, spec.scale), "C2:", label="Dryden")
    a1.axvline(spec.band, color="0.5", lw=0.8)
    a1.set_ylabel("Φ_w ((m/s)² per rad/s)")
    a1.set_title(f"Vertical gust PSD, U = {spec.velocity:.1f} m/s, L = {spec.scale:g} m, "
                 f"σ_w = {spec.gust_intensity:g} m/s", fontsize=10)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3, which="both")
    a2.semilogx(om, 100 * (f.psd(om) / exact - 1), "C1-")
    a2.axhspan(-5, 5, color="C2", alpha=0.1, label="±5 %")
    a2.axvline(spec.band, color="0.5", lw=0.8, label="rms band top")
    a2.set_xlabel("ω (rad/s)")
    a2.set_ylabel("filter / exact − 1 (%)")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3, which="both")
    return save_figure(fig, path)


def plot_output_psd(omega: np.ndarray, curves: dict, path: str | Path, title: str, ylabel: str) -> Path:
    """PSDs of a response (the paper's Figs. 7 and 10): ``curves`` maps a label to Φ_R(ω)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for label, y in curves.items():
        ax.semilogy(omega, np.maximum(y, 1e-300), label=label)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    return save_figure(fig, path)


def plot_sweeps(sw: dict, path_r: str | Path, path_q: str | Path) -> tuple[str, str]:
    """The paper's Figs. 11 (rms δ against R, Q fixed) and 12 (against Q, R fixed), von
    Kármán and white noise, deg per m/s."""
    plt = pyplot()
    names = []
    for path, grid, key, fixed, label in ((path_r, "R_grid", "R_sweep", f"Q = {sw['Q_fixed']:g}", "R"),
                                          (path_q, "Q_grid", "Q_sweep", f"R = {sw['R_fixed']:.3g}", "Q")):
        fig, ax = plt.subplots(figsize=(6.0, 4.4))
        x = np.asarray(sw[grid])
        for spec, style in (("von_karman", "C0-o"), ("white", "C1-s")):
            y = np.degrees(np.asarray(sw[f"{key}_{spec}"], dtype=float))
            ax.semilogx(x, y, style, ms=3, label="von Kármán" if spec == "von_karman" else "white noise (band-limited)")
        ax.set_xlabel(f"{label} (torsion-only state weight)" if label == "Q" else "R (control weight)")
        ax.set_ylabel("rms δ (deg per m/s rms gust)")
        ax.set_title(f"rms δ against {label}, {fixed}", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
        names.append(save_figure(fig, path).name)
    return names[0], names[1]


def deg(x: float) -> float:
    return math.degrees(x)


def plot_paper_roots(panels: dict, path: str | Path) -> Path:
    """The paper's Table 1 and 3 roots against a wing's on the complex plane: ``panels`` maps
    a title to (paper roots, wing roots), upper half plane."""
    plt = pyplot()
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.6), squeeze=False)
    for ax, (title, (paper, wing)) in zip(axes[0], panels.items()):
        p, w = np.asarray(paper), np.asarray(wing)
        w = w[w.imag >= -1e-6]
        ax.plot(p.real, p.imag, "o", mfc="none", mec="k", ms=8, label="paper")
        ax.plot(w.real, w.imag, "x", color="C3", ms=7, label="wing")
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("Re λ (1/s)")
        ax.set_ylabel("Im λ (rad/s)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].legend(loc="upper left")
    return save_figure(fig, path)
