"""Planform geometry and the doublet-lattice mesh of a trapezoidal wing.

Axes: x aft (streamwise), y outboard along the right semispan, z up; origin at the root
leading edge.  All lengths in metres.  The mesh has ``n_span`` strips with straight
streamwise edges and ``n_chord`` boxes per strip; the last ``n_chord_surface`` boxes lie
aft of the hinge line (a constant chord fraction) and, on the strips whose centre lies
inside the control surface's span, belong to the control surface.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive, check_range


@dataclass(frozen=True)
class Planform:
    """A straight-tapered, swept cantilever half wing.

    Parameters
    ----------
    semispan : float
        Root-to-tip distance along y (m).
    root_chord, tip_chord : float
        Streamwise chords (m).
    le_sweep : float
        Leading-edge sweep angle (rad), positive swept back.
    """

    semispan: float
    root_chord: float
    tip_chord: float
    le_sweep: float = 0.0

    def __post_init__(self) -> None:
        check_positive("semispan", self.semispan, "m")
        check_positive("root_chord", self.root_chord, "m")
        check_positive("tip_chord", self.tip_chord, "m")
        check_range("le_sweep", self.le_sweep, -math.radians(60), math.radians(60), unit="rad")

    def chord(self, y: np.ndarray | float) -> np.ndarray:
        """c(y) = c_r + (c_t - c_r) y / s."""
        return self.root_chord + (self.tip_chord - self.root_chord) * np.asarray(y) / self.semispan

    def x_le(self, y: np.ndarray | float) -> np.ndarray:
        """Leading-edge x(y) = y tan Λ_LE."""
        return np.asarray(y) * math.tan(self.le_sweep)

    def x_at(self, y: np.ndarray | float, fraction: np.ndarray | float) -> np.ndarray:
        """x of the point at chord fraction ``fraction`` of the section at y."""
        return self.x_le(y) + np.asarray(fraction) * self.chord(y)

    @property
    def area(self) -> float:
        """Half-wing area S/2 = s (c_r + c_t) / 2."""
        return 0.5 * self.semispan * (self.root_chord + self.tip_chord)

    @property
    def aspect_ratio(self) -> float:
        """Full-span aspect ratio (2s)^2 / S."""
        return (2.0 * self.semispan) ** 2 / (2.0 * self.area)

    @property
    def taper_ratio(self) -> float:
        return self.tip_chord / self.root_chord

    @property
    def mean_chord(self) -> float:
        """Mean geometric chord S / (2 s)."""
        return self.area / self.semispan

    def sweep_at(self, fraction: float) -> float:
        """Sweep angle (rad) of the line at a constant chord fraction."""
        dx = math.tan(self.le_sweep) * self.semispan + fraction * (self.tip_chord - self.root_chord)
        return math.atan2(dx, self.semispan)


@dataclass(frozen=True)
class ControlSurface:
    """A trailing-edge control surface: hinge at a chord fraction, between two span fractions."""

    hinge_fraction: float = 0.8
    span_start: float = 0.5
    span_end: float = 1.0

    def __post_init__(self) -> None:
        check_range("hinge_fraction", self.hinge_fraction, 0.0, 1.0, low_open=True, high_open=True)
        check_range("span_start", self.span_start, 0.0, 1.0, high_open=True)
        check_range("span_end", self.span_end, 0.0, 1.0, low_open=True)
        if self.span_end <= self.span_start:
            raise FlutterInputError(
                f"span_end must be > span_start ({self.span_start:g}), got {self.span_end:g}")


@dataclass(frozen=True)
class MeshSpec:
    """Mesh divisions: ``n_span`` strips, ``n_chord`` boxes per strip, of which the last
    ``n_chord_surface`` lie aft of the hinge line."""

    n_span: int = 17
    n_chord: int = 7
    n_chord_surface: int = 1
    #: boxes aft of the hinge line on strips off the surface (0: n_chord_surface, a uniform
    #: mesh); a finer division on the surface alone keeps its boxes' aspect ratio low
    n_chord_aft: int = 0
    #: strip edges as fractions of the semispan (n_span + 1 values from 0 to 1, increasing);
    #: empty: n_span equal strips
    span_stations: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not 0 <= int(self.n_chord_aft) <= int(self.n_chord_surface):
            raise FlutterInputError(f"n_chord_aft must lie in [0, n_chord_surface] = [0, {self.n_chord_surface}], "
                                    f"got {self.n_chord_aft}")
        if self.span_stations:
            st = np.asarray(self.span_stations, dtype=float)
            if (st.size != int(self.n_span) + 1 or not np.all(np.isfinite(st)) or abs(st[0]) > 1e-12
                    or abs(st[-1] - 1.0) > 1e-12 or np.any(np.diff(st) <= 0)):
                raise FlutterInputError(
                    f"span_stations must be n_span + 1 = {int(self.n_span) + 1} increasing fractions from 0 to 1, "
                    f"got {tuple(self.span_stations)}")
        if int(self.n_span) < 1:
            raise FlutterInputError(f"n_span must be >= 1, got {self.n_span}")
        if int(self.n_chord) < 2:
            raise FlutterInputError(f"n_chord must be >= 2, got {self.n_chord}")
        if not 1 <= int(self.n_chord_surface) < int(self.n_chord):
            raise FlutterInputError(
                f"n_chord_surface must lie in [1, n_chord - 1] = [1, {self.n_chord - 1}], "
                f"got {self.n_chord_surface}")


@dataclass(frozen=True, eq=False)
class Mesh:
    """Doublet-lattice boxes of the right half wing (arrays of length n = n_span * n_chord).

    ``corners`` is (n, 4, 3): inner-front, inner-rear, outer-rear, outer-front.
    ``j`` 3/4-chord control points, ``l`` 1/4-chord doublet-line midpoints, ``k`` box
    centres, ``p1``/``p3`` inner/outer ends of the 1/4-chord line, ``area`` (m^2),
    ``chord`` box chord at mid-span (m), ``on_surface`` control-surface flag,
    ``hinge_x`` x of the hinge line at the box's j-point span station.
    """

    planform: Planform
    spec: MeshSpec
    control: ControlSurface | None
    corners: np.ndarray
    j: np.ndarray
    l: np.ndarray  # noqa: E741 - panelaero's name for the doublet-line points
    k: np.ndarray
    p1: np.ndarray
    p3: np.ndarray
    area: np.ndarray
    chord: np.ndarray
    on_surface: np.ndarray
    hinge_x: np.ndarray
    strip: np.ndarray

    @property
    def n(self) -> int:
        return int(self.area.size)

    @property
    def n_surface(self) -> int:
        return int(np.count_nonzero(self.on_surface))

    def aspect_ratios(self) -> np.ndarray:
        """Box aspect ratio: span width over chord."""
        return (self.p3[:, 1] - self.p1[:, 1]) / self.chord


def build_mesh(planform: Planform, spec: MeshSpec = MeshSpec(),
               control: ControlSurface | None = ControlSurface()) -> Mesh:
    """Mesh the right half wing into trapezoidal boxes with straight streamwise edges.

    Chordwise, the boxes divide [0, h] into ``n_chord - n_chord_surface`` equal parts and
    [h, 1] into ``n_chord_surface`` parts (h the hinge fraction, 0.75 without a surface).
    Warns when a box's aspect ratio exceeds 4 (panelaero's modelling rule: below 3-4).
    """
    ns, nc, ncs = int(spec.n_span), int(spec.n_chord), int(spec.n_chord_surface)
    hinge = control.hinge_fraction if control is not None else 0.75
    fore = np.linspace(0.0, hinge, nc - ncs + 1)[:-1]
    fr_surface = np.concatenate([fore, np.linspace(hinge, 1.0, ncs + 1)])
    n_aft = int(spec.n_chord_aft) or ncs
    fr_off = np.concatenate([fore, np.linspace(hinge, 1.0, n_aft + 1)])
    ys = (planform.semispan * np.asarray(spec.span_stations, dtype=float) if spec.span_stations
          else np.linspace(0.0, planform.semispan, ns + 1))
    corners, j, l, k, p1, p3, area, chord, surf, hx, strip = ([] for _ in range(11))
    for i in range(ns):
        y0, y1 = ys[i], ys[i + 1]
        ym = 0.5 * (y0 + y1)
        eta = ym / planform.semispan
        surf_strip = control is not None and control.span_start <= eta <= control.span_end
        fr = fr_surface if surf_strip else fr_off
        for m in range(fr.size - 1):
            f0, f1 = fr[m], fr[m + 1]
            xf0, xr0 = planform.x_at(y0, f0), planform.x_at(y0, f1)
            xf1, xr1 = planform.x_at(y1, f0), planform.x_at(y1, f1)
            corners.append([[xf0, y0, 0.0], [xr0, y0, 0.0], [xr1, y1, 0.0], [xf1, y1, 0.0]])
            q0 = xf0 + 0.25 * (xr0 - xf0)
            q1 = xf1 + 0.25 * (xr1 - xf1)
            p1.append([q0, y0, 0.0])
            p3.append([q1, y1, 0.0])
            l.append([0.5 * (q0 + q1), ym, 0.0])
            cm = planform.chord(ym)
            xm = planform.x_at(ym, f0)
            j.append([xm + 0.75 * (f1 - f0) * cm, ym, 0.0])
            k.append([xm + 0.5 * (f1 - f0) * cm, ym, 0.0])
            area.append((y1 - y0) * 0.5 * ((xr0 - xf0) + (xr1 - xf1)))
            chord.append((f1 - f0) * cm)
            surf.append(bool(surf_strip and m >= nc - ncs))
            hx.append(float(planform.x_at(ym, hinge)))
            strip.append(i)
    mesh = Mesh(planform=planform, spec=spec, control=control,
                corners=np.array(corners), j=np.array(j), l=np.array(l), k=np.array(k),
                p1=np.array(p1), p3=np.array(p3), area=np.array(area), chord=np.array(chord),
                on_surface=np.array(surf), hinge_x=np.array(hx), strip=np.array(strip))
    ar = mesh.aspect_ratios()
    if np.max(ar) > 4.0:
        warnings.warn(f"mesh box aspect ratio up to {np.max(ar):.2f} exceeds 4 "
                      f"(doublet-lattice accuracy degrades; refine chordwise or add strips)",
                      stacklevel=2)
    return mesh


def full_span_aerogrid(mesh: Mesh) -> dict:
    """panelaero aerogrid of the full span: the right half followed by its mirror image.

    The mirrored box i is the image of right box i, so that for a symmetric normalwash
    Q_sym = Q[:n, :n] + Q[:n, n:].  Every box is defined left to right (P1 at the smaller
    y) with its normal +z, as panelaero requires (its own ``xz_symmetry`` flips normals
    and is wrong for k > 0: 40-140 % errors in Δcp, measured against the full span).
    """
    def mirror(p: np.ndarray) -> np.ndarray:
        q = p.copy()
        q[:, 1] = -q[:, 1]
        return q

    n = mesh.n
    normals = np.tile([0.0, 0.0, 1.0], (2 * n, 1))
    return {
        "offset_j": np.vstack([mesh.j, mirror(mesh.j)]),
        "offset_l": np.vstack([mesh.l, mirror(mesh.l)]),
        "offset_k": np.vstack([mesh.k, mirror(mesh.k)]),
        # on the left half the outer end (image of P3) has the smaller y: it becomes P1
        "offset_P1": np.vstack([mesh.p1, mirror(mesh.p3)]),
        "offset_P3": np.vstack([mesh.p3, mirror(mesh.p1)]),
        "N": normals,
        "A": np.concatenate([mesh.area, mesh.area]),
        "l": np.concatenate([mesh.chord, mesh.chord]),
        "n": 2 * n,
    }
