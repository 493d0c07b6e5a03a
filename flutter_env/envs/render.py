"""Pictures of the environment: the planform coloured by deflection, δ, and the recent
history of tip deflection and δ."""

from __future__ import annotations

import math

import numpy as np


def draw_frame(core, i: int, history: list[tuple[float, float]], width: int = 640, height: int = 400) -> np.ndarray:
    """RGB array (height, width, 3) of copy ``i``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 2, 1)
    wing = core.wing
    pf = wing.planform
    yy, ff = np.meshgrid(np.linspace(0, pf.semispan, 30), np.linspace(0, 1, 12))
    xx = pf.x_at(yy, ff)
    z, _ = wing.modes.evaluate(xx.ravel(), yy.ravel())
    n_modes = core.n_plant // 3
    defl = (core.z[i, :n_modes] @ z).reshape(xx.shape) * 1e3
    lim = max(float(np.abs(defl).max()), 1e-6)
    cs = ax.contourf(yy, xx, defl, levels=np.linspace(-lim, lim, 21), cmap="RdBu_r")
    fig.colorbar(cs, ax=ax, label="deflection (mm)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m), aft")
    c = core.cond[i]
    ax.set_title(f"Mach {c.mach:g}, q̄ = {c.qbar_ratio:.2f} q̄_F\nδ = {math.degrees(core.delta[i]):+.3f} deg",
                 fontsize=9)
    h = np.array(history[-500:]) if history else np.zeros((1, 2))
    t = (np.arange(len(h)) - len(h) + 1) * core.dt
    a1 = fig.add_subplot(2, 2, 2)
    a1.plot(t, h[:, 0] * 1e3, "C0")
    a1.axhline(core.divergence_tip * 1e3, color="r", lw=0.6)
    a1.axhline(-core.divergence_tip * 1e3, color="r", lw=0.6)
    a1.set_ylabel("tip (mm)", fontsize=8)
    a2 = fig.add_subplot(2, 2, 4)
    a2.plot(t, np.degrees(h[:, 1]), "C1")
    lim_d = math.degrees(core.position_limit)
    a2.axhline(lim_d, color="r", lw=0.6)
    a2.axhline(-lim_d, color="r", lw=0.6)
    a2.set_ylabel("δ (deg)", fontsize=8)
    a2.set_xlabel("time (s)", fontsize=8)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()


def show(frame: np.ndarray, fig=None):
    """Display a frame in a window (``human`` render mode)."""
    import matplotlib.pyplot as plt

    if fig is None:
        plt.ion()
        fig = plt.figure()
        fig.add_subplot(1, 1, 1).imshow(frame)
    else:
        fig.axes[0].images[0].set_data(frame)
    fig.canvas.draw_idle()
    plt.pause(0.001)
    return fig
