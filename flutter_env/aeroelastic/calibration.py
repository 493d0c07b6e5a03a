"""How far a wing is from the paper's: every published number, its target and tolerance.

One row per target (the calibration targets of the default wing ``newsom``):

* natural frequencies of modes 1 and 5 (5.92, 59.30 Hz; 1 %);
* root-locus flutter q̄ and ω at Mach 0.9 and 0.7 (2 % / 3 %);
* Table 1 at the design point q̄ = 1.5 q̄_F: each complex root's modulus (5 %) and damping
  ratio ζ = -Re λ / |λ| (0.03), the flutter root's real part (10 %), the five real (lag) roots
  (10 %);
* Table 3: the partial-state flutter-mode ζ (0.03);
* rms δ and δ̇ per unit von Kármán gust of the full-state (Q = 0) and partial-state laws at
  Mach 0.9 by Eq. 17 (15 %); at Mach 0.7 reported against the Mach 0.9 values, no target.

Roots are paired with the paper's by role: the flutter root is the upper-half-plane root
with the largest real part, the other four complex roots are sorted by frequency; the real
roots are sorted.  The normalised residual of a row is its error over its tolerance, so
|r| ≤ 1 means the target is met.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_env.aeroelastic import published
from flutter_env.analysis.regulator import flutter_mode, q0_design
from flutter_env.analysis.spectral import rms_eq17
from flutter_env.records import markdown

#: (kind, tolerance): kind 'rel' compares value/paper - 1, 'abs' value - paper
TOLERANCES = {"frequency": ("rel", 0.01), "flutter_qbar": ("rel", 0.02), "flutter_omega": ("rel", 0.03),
              "modulus": ("rel", 0.05), "zeta": ("abs", 0.03), "flutter_real": ("rel", 0.10),
              "real_root": ("rel", 0.10), "rms": ("rel", 0.15)}


@dataclass(frozen=True)
class Target:
    """One published number against the wing's: ``error`` is relative or absolute as
    ``kind`` says; ``residual`` = error / tolerance (None where there is no target)."""

    name: str
    paper: float
    wing: float
    kind: str
    tolerance: float | None
    unit: str = ""

    @property
    def error(self) -> float:
        if self.kind == "rel":
            return self.wing / self.paper - 1.0 if self.paper != 0 else math.inf
        return self.wing - self.paper

    @property
    def residual(self) -> float | None:
        return None if self.tolerance is None else self.error / self.tolerance

    @property
    def met(self) -> bool | None:
        r = self.residual
        return None if r is None else bool(abs(r) <= 1.0)

    def as_dict(self) -> dict:
        return {"name": self.name, "paper": self.paper, "wing": self.wing, "unit": self.unit, "kind": self.kind,
                "tolerance": self.tolerance, "error": self.error, "residual": self.residual, "met": self.met}


def _row(name: str, paper: float, wing: float, group: str, unit: str = "", target: bool = True) -> Target:
    kind, tol = TOLERANCES[group]
    return Target(name, float(paper), float(wing), kind, tol if target else None, unit)


def split_roots(eigs: np.ndarray, n_complex: int) -> tuple[list[complex], np.ndarray]:
    """(the ``n_complex`` most oscillatory roots of the upper half plane, by Im λ / |λ|,
    flutter root (largest real part) first, the rest by frequency; the real parts of all
    other roots, sorted).  A lag root pair that coupling has made slightly complex counts
    as two real roots."""
    e = np.asarray(eigs)
    up = e[e.imag > 1e-6]
    order = np.argsort(-up.imag / np.abs(up))
    cx, leftover = up[order[:n_complex]], up[order[n_complex:]]
    flutter = cx[np.argmax(cx.real)]
    rest = sorted((c for c in cx if c != flutter), key=lambda c: c.imag)
    reals = np.concatenate([e[np.abs(e.imag) <= 1e-6].real, leftover.real, leftover.real])
    return [complex(flutter)] + [complex(c) for c in rest], np.sort(reals)


def zeta(lam: complex) -> float:
    return float(-lam.real / abs(lam))


@dataclass(frozen=True, eq=False)
class DesignPoint:
    """What the comparison needs of one Mach number at q̄ = 1.5 q̄_F."""

    mach: float
    qbar_flutter: float
    omega_flutter: float
    open_loop: np.ndarray
    partial_loop: np.ndarray
    rms_full: tuple[float, float]  # deg, deg/s per m/s
    rms_partial: tuple[float, float]


def design_point(wing, mach: float) -> DesignPoint:
    """Flutter point, open-loop and partial-state eigenvalues and Eq. 17 rms of both Q = 0 laws."""

    model = wing.model(mach)
    fp = model.flutter()
    d = q0_design(model, published.DESIGN_MARGIN)
    ss = d.ss

    def rms(gain):
        r = rms_eq17(ss, gain, ["delta", "delta_rate"], d.gust, d.band)
        return math.degrees(r["delta"]), math.degrees(r["delta_rate"])

    return DesignPoint(mach=float(mach), qbar_flutter=fp.qbar, omega_flutter=fp.omega,
                       open_loop=np.linalg.eigvals(ss.A), partial_loop=np.linalg.eigvals(ss.A + ss.B @ d.partial),
                       rms_full=rms(d.full), rms_partial=rms(d.partial))


def partial_flutter_root(point: DesignPoint) -> complex:
    """The partial-state loop's flutter-mode root: the one nearest the open-loop flutter root
    mirrored into the left half plane (where the full-state Q = 0 law puts it)."""

    return flutter_mode(point.open_loop, point.partial_loop)[1]


def compare_with_paper(wing, machs: tuple[float, ...] = (0.9, 0.7),
                       points: dict[float, DesignPoint] | None = None) -> list[Target]:
    """Every target of the module docstring, computed on ``wing`` (``points`` reuses design
    points already computed)."""
    f = wing.modes.frequencies_hz
    rows = [_row("mode 1 frequency", published.NATURAL_FREQUENCIES_HZ[0], f[0], "frequency", "Hz"),
            _row(f"mode {len(f)} frequency", published.NATURAL_FREQUENCIES_HZ[1], f[-1], "frequency", "Hz")]
    points = dict(points or {})
    for mach in machs:
        p = points.get(mach) or design_point(wing, mach)
        points[mach] = p
        m = f"M{mach:g}"
        rows += [_row(f"{m} flutter q̄ (root locus)", published.FLUTTER_QBAR_RFA[mach], p.qbar_flutter,
                      "flutter_qbar", "Pa"),
                 _row(f"{m} flutter ω", published.FLUTTER_OMEGA[mach], p.omega_flutter, "flutter_omega", "rad/s")]
        paper_cx = [complex(a, b) for a, b in published.TABLE1_COMPLEX[mach]]
        cx, re = split_roots(p.open_loop, len(paper_cx))
        for i, (ours, ref) in enumerate(zip(cx, paper_cx)):
            label = "flutter root" if i == 0 else f"root {i + 1}"
            rows += [_row(f"{m} Table 1 {label} |λ|", abs(ref), abs(ours), "modulus", "1/s"),
                     _row(f"{m} Table 1 {label} ζ", zeta(ref), zeta(ours), "zeta")]
        rows.append(_row(f"{m} Table 1 flutter root Re λ", paper_cx[0].real, cx[0].real, "flutter_real", "1/s"))
        for i, (ours, ref) in enumerate(zip(re, sorted(published.TABLE1_REAL[mach]))):
            rows.append(_row(f"{m} Table 1 real root {i + 1}", ref, ours, "real_root", "1/s"))
        ref3 = complex(*published.TABLE3_COMPLEX[mach][0])
        rows.append(_row(f"{m} Table 3 partial-state flutter-mode ζ", zeta(ref3), zeta(partial_flutter_root(p)),
                         "zeta"))
        target = mach == 0.9
        full, part = published.FULL_STATE_Q0, published.PARTIAL_STATE
        rows += [_row(f"{m} rms δ, full state Q = 0", full["rms_delta_deg"], p.rms_full[0], "rms", "deg/(m/s)",
                      target),
                 _row(f"{m} rms δ̇, full state Q = 0", full["rms_delta_rate_deg_s"], p.rms_full[1], "rms",
                      "deg/s/(m/s)", target),
                 _row(f"{m} rms δ, partial state", part["rms_delta_deg"], p.rms_partial[0], "rms", "deg/(m/s)",
                      target),
                 _row(f"{m} rms δ̇, partial state", part["rms_delta_rate_deg_s"], p.rms_partial[1], "rms",
                      "deg/s/(m/s)", target)]
    return rows


def residual_vector(rows: list[Target]) -> np.ndarray:
    """The targets' normalised residuals (rows without a target left out); rms rows as
    log ratios over log(1 + tolerance), so that a factor of 100 does not swamp the rest."""
    out = []
    for r in rows:
        if r.tolerance is None:
            continue
        if r.name.split(", ")[0].endswith(("rms δ", "rms δ̇")) and r.wing > 0 and r.paper > 0:
            out.append(math.log(r.wing / r.paper) / math.log1p(r.tolerance))
        else:
            out.append(r.residual)
    return np.asarray(out, dtype=float)


def residual_table(rows: list[Target]) -> list[str]:
    """Markdown: target, paper, wing, error, tolerance, met."""
    cells = []
    for r in rows:
        err = f"{100 * r.error:+.1f} %" if r.kind == "rel" else f"{r.error:+.3f}"
        tol = "—" if r.tolerance is None else (f"{100 * r.tolerance:.0f} %" if r.kind == "rel" else f"{r.tolerance:g}")
        met = "—" if r.met is None else ("yes" if r.met else "**no**")
        cells.append((r.name, f"{r.paper:.4g} {r.unit}", f"{r.wing:.4g} {r.unit}", err, tol, met))
    return markdown.table(("target", "paper", "wing", "error", "tolerance", "met"), cells)


def published_roots(table: int, mach: float) -> np.ndarray:
    """The paper's Table 1, 2 or 3 at one Mach number: the roots of the upper half plane and
    the real roots (a conjugate pair listed once).  Table 2 is Table 1 with the unstable pair
    reflected about the imaginary axis (the paper's own statement of its Q = 0 law)."""
    if table in (1, 2):
        cx = [complex(a, b) for a, b in published.TABLE1_COMPLEX[mach]]
        if table == 2:
            cx = [complex(-abs(c.real), c.imag) if c.real > 0 else c for c in cx]
        real = published.TABLE1_REAL[mach]
    elif table == 3:
        cx = [complex(a, b) for a, b in published.TABLE3_COMPLEX[mach]]
        real = published.TABLE3_REAL[mach]
    else:
        raise ValueError(f"table must be 1, 2 or 3, got {table}")
    return np.array(cx + [complex(r, 0.0) for r in real])


def pair_roots(paper: np.ndarray, eigs: np.ndarray) -> list[tuple[complex | None, complex | None]]:
    """(paper root, wing root) pairs, each conjugate pair once, matched to minimise the total
    distance |λ_paper − λ_wing| (``scipy.optimize.linear_sum_assignment``); a root without a
    partner (a lag pair on one side, two real roots on the other) is paired with None."""
    from scipy.optimize import linear_sum_assignment

    e = np.asarray(eigs)
    ours = e[e.imag >= -1e-6]
    p = np.asarray(paper)
    cost = np.abs(p[:, None] - ours[None, :])
    rows, cols = linear_sum_assignment(cost)
    pairs: list[tuple[complex | None, complex | None]] = [(complex(p[i]), complex(ours[j])) for i, j in zip(rows, cols)]
    pairs += [(complex(p[i]), None) for i in sorted(set(range(p.size)) - set(rows))]
    pairs += [(None, complex(ours[j])) for j in sorted(set(range(ours.size)) - set(cols))]
    return sorted(pairs, key=lambda pr: -abs((pr[0] if pr[0] is not None else pr[1]).imag))


def root_table(paper: np.ndarray, eigs: np.ndarray) -> list[str]:
    """Markdown: the paper's roots beside the wing's, pair by pair (:func:`pair_roots`)."""
    def cells(c):
        return ("—", "—", "—") if c is None else (f"{c.real:.3f}", f"{c.imag:.3f}", f"{zeta(c):.3f}")

    rows = []
    for a, b in pair_roots(paper, eigs):
        err = f"{100 * (abs(b) / abs(a) - 1):+.1f} %" if a is not None and b is not None else "—"
        rows.append(cells(a) + cells(b) + (err,))
    return markdown.table(("paper Re λ", "paper Im λ", "ζ", "wing Re λ", "wing Im λ", "ζ", "|λ| error"), rows)
