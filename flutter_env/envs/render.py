"""Pictures of the environment: the planform coloured by deflection, a gauge of δ against
its limit, and the recent history of tip deflection and δ.

:class:`FrameRenderer` draws the static parts (axes, labels, limit lines, colour bar) once
with matplotlib and rasterises the moving parts with numpy into that background each
frame: the planform's deflection field from the mode shapes sampled once at the pixels,
and the traces as pixel polylines.  About a millisecond a frame.
"""

from __future__ import annotations

import math

import numpy as np

HISTORY_STEPS = 500
#: frames a second of a video (the environments' ``render_fps``): every step is a frame, so a
#: video at 50 fps plays the 2-ms steps ten times slower than real time (a 10 Hz flutter mode
#: at 1 Hz); the ``human`` window draws every :data:`HUMAN_EVERY`-th step, 50 frames a second of
#: flight
RENDER_FPS = 50
HUMAN_EVERY = 10


class FrameRenderer:
    """RGB frames (height, width, 3) of one copy of a core (module docstring)."""

    def __init__(self, core, width: int = 640, height: int = 400):
        from matplotlib import colormaps
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.core = core
        self.w, self.h = int(width), int(height)
        wing = core.wing
        if not hasattr(wing, "planform"):  # a typical section: a strip of its chord
            from types import SimpleNamespace

            chord = 2.0 * getattr(wing, "semichord", 0.5)
            pf = SimpleNamespace(semispan=chord, x_at=lambda y, f: f * chord,
                                 chord=lambda y: np.full(np.shape(y), chord))
            self._section = True
        else:
            pf = wing.planform
            self._section = False
        n_modes = core.n_modes
        self.tip_lim = core.divergence_tip
        self.d_lim = core.position_limit
        self.deflection_scale = 0.25 * core.divergence_tip  # colour range ± this (m)
        fig = Figure(figsize=(self.w / 100, self.h / 100), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes([0.1, 0.12, 0.36, 0.78])
        s = pf.semispan
        xs = [pf.x_at(0.0, 0.0), pf.x_at(s, 0.0), pf.x_at(s, 1.0), pf.x_at(0.0, 1.0)]
        ax.plot([0, s, s, 0, 0], [xs[0], xs[1], xs[2], xs[3], xs[0]], "k-", lw=0.8)
        xmin, xmax = min(xs) - 0.05 * s, max(xs) + 0.05 * s
        ax.set_xlim(-0.02 * s, 1.02 * s)
        ax.set_ylim(xmax, xmin)
        ax.set_xlabel("y (m)", fontsize=8)
        ax.set_ylabel("x (m), aft", fontsize=8)
        ax.set_title(f"{wing.name}: deflection (± {self.deflection_scale * 1e3:.0f} mm)", fontsize=8)
        ax.tick_params(labelsize=7)
        a1 = fig.add_axes([0.56, 0.57, 0.41, 0.33])
        a2 = fig.add_axes([0.56, 0.12, 0.41, 0.33])
        t0 = -HISTORY_STEPS * core.dt
        for a, lim, lab in ((a1, self.tip_lim * 1e3, "tip (mm)"), (a2, math.degrees(self.d_lim), "δ (deg)")):
            a.set_xlim(t0, 0.0)
            a.set_ylim(-1.1 * lim, 1.1 * lim)
            a.axhline(lim, color="r", lw=0.6)
            a.axhline(-lim, color="r", lw=0.6)
            a.axhline(0.0, color="0.8", lw=0.5)
            a.set_ylabel(lab, fontsize=8)
            a.tick_params(labelsize=7)
        a2.set_xlabel("time (s)", fontsize=8)
        c = core.cond[0]
        fig.text(0.56, 0.94, "not reset yet" if c is None else
                 f"Mach {c.mach:g}, q̄ = {c.qbar_ratio:.2f} q̄_F, red: limits", fontsize=8)
        canvas.draw()
        self.background = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
        self._ax_px = {name: self._pixels(a) for name, a in (("wing", ax), ("tip", a1), ("delta", a2))}
        self._lims = {"wing": (ax.get_xlim(), ax.get_ylim()), "tip": (a1.get_xlim(), a1.get_ylim()),
                      "delta": (a2.get_xlim(), a2.get_ylim())}
        self._map_planform(wing, pf, s, n_modes, chord if self._section else None)
        self._lut = (np.asarray(colormaps["RdBu_r"](np.linspace(0, 1, 256)))[:, :3] * 255).astype(np.uint8)

    def _map_planform(self, wing, pf, s: float, n_modes: int, chord: float | None) -> None:
        """The planform's pixels, and each mode's deflection there (a section: plunge and
        pitch about its elastic axis over its chord ``chord``)."""
        x0, y0, x1, y1 = self._ax_px["wing"]
        cols, rows = np.meshgrid(np.arange(x0, x1), np.arange(y0, y1))
        (ylo, yhi), (x_bottom, x_top) = self._lims["wing"]  # x axis drawn downward (aft)
        yy = ylo + (cols + 0.5 - x0) / (x1 - x0) * (yhi - ylo)
        xx = x_top + (rows + 0.5 - y0) / (y1 - y0) * (x_bottom - x_top)
        inside = (yy >= 0) & (yy <= s)
        f = np.where(inside, (xx - pf.x_at(np.clip(yy, 0, s), 0.0)) / np.maximum(pf.chord(np.clip(yy, 0, s)), 1e-9),
                     -1.0)
        inside &= (f >= 0) & (f <= 1)
        self._rows, self._cols = rows[inside], cols[inside]
        if self._section:  # plunge h (down positive) and pitch α about the elastic axis, z up
            b = chord / 2.0
            x_ea = b * (1.0 + getattr(wing, "a", 0.0))
            self._shapes = np.vstack([-np.ones(self._rows.size), -(xx[inside] - x_ea)])[:n_modes]
        else:
            z, _ = wing.modes.evaluate(xx[inside], yy[inside])
            self._shapes = np.asarray(z)[:n_modes]  # (n_modes, pixels)

    def _pixels(self, ax) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of an axes in image pixels (y down)."""
        bb = ax.get_window_extent()
        return (int(math.ceil(bb.x0)) + 1, int(math.ceil(self.h - bb.y1)) + 1,
                int(math.floor(bb.x1)) - 1, int(math.floor(self.h - bb.y0)) - 1)

    def _trace(self, img: np.ndarray, name: str, values: np.ndarray, color: tuple[int, int, int]) -> None:
        x0, y0, x1, y1 = self._ax_px[name]
        (tlo, thi), (vlo, vhi) = self._lims[name]
        n = values.size
        if n < 1:
            return
        t = (np.arange(n) - n + 1) * self.core.dt
        px = np.clip(np.round(x0 + (t - tlo) / (thi - tlo) * (x1 - x0)).astype(int), x0, x1 - 1)
        py = np.clip(np.round(y1 - (values - vlo) / (vhi - vlo) * (y1 - y0)).astype(int), y0, y1 - 1)
        img[py, px] = color
        if n > 1:  # vertical runs between consecutive samples in one column
            lo, hi = np.minimum(py[:-1], py[1:]), np.maximum(py[:-1], py[1:])
            for a, b, c in zip(lo[hi > lo + 1], hi[hi > lo + 1], px[1:][hi > lo + 1]):
                img[a:b, c] = color

    def frame(self, i: int, history: list[tuple[float, float]]) -> np.ndarray:
        core = self.core
        img = self.background.copy()
        n_modes = core.n_modes
        d = core.z[i, :n_modes] @ self._shapes
        idx = np.clip(np.round((d / self.deflection_scale + 1.0) * 127.5), 0, 255).astype(np.int64)
        img[self._rows, self._cols] = self._lut[idx]
        # δ gauge: a bar along the top of the planform panel, full width = ± the position limit
        x0, y0, x1, _ = self._ax_px["wing"]
        mid = (x0 + x1) // 2
        frac = float(np.clip(core.delta[i] / self.d_lim, -1.0, 1.0))
        end = int(round(mid + frac * (x1 - x0) / 2))
        a, b = sorted((mid, end))
        img[y0 + 2:y0 + 8, a:b + 1] = (214, 96, 77) if abs(frac) >= 1.0 - 1e-9 else (33, 102, 172)
        img[y0 + 1:y0 + 9, mid] = 0
        if history:
            h = np.asarray(history[-HISTORY_STEPS:], dtype=float)
            self._trace(img, "tip", h[:, 0] * 1e3, (31, 119, 180))
            self._trace(img, "delta", np.degrees(h[:, 1]), (255, 127, 14))
        return img


def draw_frame(core, i: int, history: list[tuple[float, float]], width: int = 640, height: int = 400) -> np.ndarray:
    """One RGB frame (a fresh :class:`FrameRenderer`; environments keep theirs)."""
    return FrameRenderer(core, width, height).frame(i, history)


def show(frame: np.ndarray, fig=None):
    """Display a frame in a window (``human`` render mode): one axes filling a figure of the
    frame's size, its image updated in place and blitted where the backend can (about 14 ms a
    frame with a full Agg draw, measured; the environment draws every :data:`HUMAN_EVERY`-th
    step)."""
    import matplotlib.pyplot as plt

    if fig is None:
        plt.ion()
        h, w = frame.shape[:2]
        fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
        ax = fig.add_axes([0, 0, 1, 1])
        ax.set_axis_off()
        ax.imshow(frame, interpolation="none")
        fig.canvas.draw()
        return fig
    ax = fig.axes[0]
    ax.images[0].set_data(frame)
    if getattr(fig.canvas, "supports_blit", False):
        ax.draw_artist(ax.images[0])
        fig.canvas.blit(ax.bbox)
    else:
        fig.canvas.draw_idle()
    fig.canvas.flush_events()
    return fig
