"""Structural dynamics: a cantilever bending-torsion beam solved by finite elements into
natural modes, and modes handed in directly.

Beam model
----------
The elastic axis starts at the root point (x0, 0) and runs at the sweep angle Λ (rad,
positive swept back) for the length L = s / cos Λ.  Cross sections are rigid and normal
to the axis.  With ξ along the axis and η normal to it (positive aft),

    ξ = (x - x0) sin Λ + y cos Λ,    η = (x - x0) cos Λ - y sin Λ,
    z(x, y) = w(ξ) - η φ(ξ)                                     (plunge w up, twist φ nose up)
    ∂z/∂x  = w'(ξ) sin Λ - φ(ξ) cos Λ - η φ'(ξ) sin Λ

so that a swept-back wing bending upwards (w' > 0) loses streamwise incidence: the
bending-induced wash-out of swept wings.  Energies per unit axis length:

    T = ½ (m ẇ² - 2 S ẇ φ̇ + I_α φ̇²),   S = m e   (e: centre of mass aft of the axis)
    V = ½ (EI w''² + GJ φ'²)

discretised with Hermite cubics for w and linear elements for φ (3 DOF a node: w, w', φ),
clamped at the root.  The generalised eigenproblem K φ = ω² M φ gives the modes,
mass-normalised (φᵀ M φ = 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from flutter_env._validate import FlutterInputError, check_positive

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)
_GAUSS_S = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


@dataclass(frozen=True, eq=False)
class BeamModel:
    """Discretised beam: node stations along the axis and element properties.

    Parameters
    ----------
    x0 : float
        Streamwise x of the elastic axis at the root (m).
    sweep : float
        Sweep of the elastic axis (rad).
    nodes : ndarray
        Axis coordinates ξ of the nodes (m), from 0 to L.
    EI, GJ, m, I_alpha, e_cg : ndarray
        Per element: bending and torsional stiffness (N m²), mass per length (kg/m),
        mass moment of inertia about the axis per length (kg m), centre-of-mass offset
        aft of the axis (m).
    """

    x0: float
    sweep: float
    nodes: np.ndarray
    EI: np.ndarray
    GJ: np.ndarray
    m: np.ndarray
    I_alpha: np.ndarray
    e_cg: np.ndarray

    def __post_init__(self) -> None:
        ne = self.nodes.size - 1
        if ne < 1 or np.any(np.diff(self.nodes) <= 0):
            raise FlutterInputError("nodes must be strictly increasing with at least 2 entries")
        for name in ("EI", "GJ", "m", "I_alpha"):
            arr = np.asarray(getattr(self, name))
            if arr.shape != (ne,):
                raise FlutterInputError(f"{name} must have one value per element ({ne}), got {arr.shape}")
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise FlutterInputError(f"{name} must be finite and > 0 everywhere, min {np.min(arr):.4g}")
        mi = np.asarray(self.I_alpha) - np.asarray(self.m) * np.asarray(self.e_cg) ** 2
        if np.any(mi <= 0):
            raise FlutterInputError(
                "I_alpha must exceed m e_cg^2 (inertia about the centre of mass must be > 0)")

    @property
    def length(self) -> float:
        return float(self.nodes[-1])


def uniform_beam(length: float, n_elements: int, *, EI: float, GJ: float, m: float, I_alpha: float,
                 e_cg: float, x0: float = 0.0, sweep: float = 0.0) -> BeamModel:
    """A uniform beam of ``n_elements`` equal elements."""
    check_positive("length", length, "m")
    nodes = np.linspace(0.0, length, int(n_elements) + 1)
    ones = np.ones(int(n_elements))
    return BeamModel(x0=x0, sweep=sweep, nodes=nodes, EI=EI * ones, GJ=GJ * ones, m=m * ones,
                     I_alpha=I_alpha * ones, e_cg=e_cg * ones)


def _hermite(s: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hermite shape functions, first and second ξ-derivatives at local s in [0, 1]."""
    s = np.asarray(s, dtype=float)
    n = np.stack([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3), 3 * s**2 - 2 * s**3, h * (-s**2 + s**3)])
    dn = np.stack([(-6 * s + 6 * s**2) / h, 1 - 4 * s + 3 * s**2, (6 * s - 6 * s**2) / h, -2 * s + 3 * s**2])
    d2n = np.stack([(-6 + 12 * s) / h**2, (-4 + 6 * s) / h, (6 - 12 * s) / h**2, (-2 + 6 * s) / h])
    return n, dn, d2n


def assemble(beam: BeamModel) -> tuple[np.ndarray, np.ndarray]:
    """Global mass and stiffness matrices (3 DOF a node: w, w', φ), root DOFs removed."""
    nn = beam.nodes.size
    ndof = 3 * nn
    M = np.zeros((ndof, ndof))
    K = np.zeros((ndof, ndof))
    for e in range(nn - 1):
        h = beam.nodes[e + 1] - beam.nodes[e]
        n, _, d2n = _hermite(_GAUSS_S, h)
        nphi = np.stack([1 - _GAUSS_S, _GAUSS_S])
        w = _GAUSS_W * h
        kb = beam.EI[e] * (d2n * w) @ d2n.T
        mb = beam.m[e] * (n * w) @ n.T
        mt = beam.I_alpha[e] * (nphi * w) @ nphi.T
        mc = -beam.m[e] * beam.e_cg[e] * (n * w) @ nphi.T
        kt = beam.GJ[e] / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
        iw = [3 * e, 3 * e + 1, 3 * e + 3, 3 * e + 4]
        ip = [3 * e + 2, 3 * e + 5]
        K[np.ix_(iw, iw)] += kb
        K[np.ix_(ip, ip)] += kt
        M[np.ix_(iw, iw)] += mb
        M[np.ix_(ip, ip)] += mt
        M[np.ix_(iw, ip)] += mc
        M[np.ix_(ip, iw)] += mc.T
    return M[3:, 3:], K[3:, 3:]


@dataclass(frozen=True, eq=False)
class BeamShapes:
    """Mode shapes of a beam, evaluated anywhere on the planform (see module docstring)."""

    beam: BeamModel
    nodal: np.ndarray  # (3 * n_nodes, n_modes), root DOFs included (zero)

    def axis_coordinates(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        sl, cl = math.sin(self.beam.sweep), math.cos(self.beam.sweep)
        xi = (np.asarray(x) - self.beam.x0) * sl + np.asarray(y) * cl
        eta = (np.asarray(x) - self.beam.x0) * cl - np.asarray(y) * sl
        return xi, eta

    def beam_fields(self, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """w, w', φ, φ' at axis stations ξ, each (n_modes, n_points).

        Inboard of the root (ξ < 0) the wing is clamped; outboard of the tip the section
        moves rigidly with the tip."""
        nodes = self.beam.nodes
        L = nodes[-1]
        xi = np.atleast_1d(np.asarray(xi, dtype=float))
        xc = np.clip(xi, 0.0, L)
        e = np.clip(np.searchsorted(nodes, xc, side="right") - 1, 0, nodes.size - 2)
        h = nodes[e + 1] - nodes[e]
        s = (xc - nodes[e]) / h
        nm = self.nodal.shape[1]
        w = np.zeros((nm, xi.size))
        dw = np.zeros_like(w)
        phi = np.zeros_like(w)
        dphi = np.zeros_like(w)
        for p in range(xi.size):
            n, dn, _ = _hermite(np.array([s[p]]), h[p])
            iw = [3 * e[p], 3 * e[p] + 1, 3 * e[p] + 3, 3 * e[p] + 4]
            ip = [3 * e[p] + 2, 3 * e[p] + 5]
            w[:, p] = n[:, 0] @ self.nodal[iw]
            dw[:, p] = dn[:, 0] @ self.nodal[iw]
            phi[:, p] = np.array([1 - s[p], s[p]]) @ self.nodal[ip]
            dphi[:, p] = np.array([-1.0, 1.0]) @ self.nodal[ip] / h[p]
        inboard = xi < 0.0
        w[:, inboard] = dw[:, inboard] = phi[:, inboard] = dphi[:, inboard] = 0.0
        outboard = xi > L
        if np.any(outboard):
            w[:, outboard] += dw[:, outboard] * (xi[outboard] - L)
            dphi[:, outboard] = 0.0
        return w, dw, phi, dphi

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement z and streamwise slope ∂z/∂x of every mode at points (x, y)."""
        xi, eta = self.axis_coordinates(x, y)
        w, dw, phi, dphi = self.beam_fields(xi)
        sl, cl = math.sin(self.beam.sweep), math.cos(self.beam.sweep)
        z = w - eta * phi
        dzdx = dw * sl - phi * cl - eta * dphi * sl
        return z, dzdx


@dataclass(frozen=True, eq=False)
class TabulatedShapes:
    """Mode shapes handed in at points, interpolated by a thin-plate-spline RBF.

    The slope ∂z/∂x is taken from the user's values when given, otherwise from a central
    difference of the interpolant (step 1e-4 of the point cloud's extent)."""

    points: np.ndarray  # (n_points, 2)
    z: np.ndarray  # (n_modes, n_points)
    dzdx: np.ndarray | None = None

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        from scipy.interpolate import RBFInterpolator

        xy = np.column_stack([np.ravel(x), np.ravel(y)])
        rz = RBFInterpolator(self.points, self.z.T, kernel="thin_plate_spline")
        z = rz(xy).T
        if self.dzdx is not None:
            dz = RBFInterpolator(self.points, self.dzdx.T, kernel="thin_plate_spline")(xy).T
        else:
            hstep = 1e-4 * float(np.ptp(self.points[:, 0]) + np.ptp(self.points[:, 1]))
            dx = np.array([hstep, 0.0])
            dz = ((rz(xy + dx) - rz(xy - dx)) / (2 * hstep)).T
        return z, dz


@dataclass(frozen=True, eq=False)
class Modes:
    """Natural modes: circular frequencies ω_i (rad/s), generalised masses M_i (kg·m² per
    unit modal amplitude, 1 for mass-normalised modes) and shapes Z_i(x, y).

    The modal equations (the paper's Eq. 2) are M_i q̈_i + M_i ω_i² q_i = Q_i."""

    omega: np.ndarray
    generalized_mass: np.ndarray
    shapes: BeamShapes | TabulatedShapes
    labels: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        om = np.asarray(self.omega, dtype=float)
        if om.ndim != 1 or om.size < 1 or not np.all(np.isfinite(om)) or np.any(om <= 0):
            raise FlutterInputError(f"natural frequencies must be finite and > 0, got {om.tolist()}")
        gm = np.asarray(self.generalized_mass, dtype=float)
        if gm.shape != om.shape or np.any(~np.isfinite(gm)) or np.any(gm <= 0):
            raise FlutterInputError("generalized_mass must be finite, > 0 and one per mode")

    @property
    def n(self) -> int:
        return int(np.asarray(self.omega).size)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.asarray(self.omega) / (2.0 * math.pi)

    @property
    def mass_matrix(self) -> np.ndarray:
        return np.diag(np.asarray(self.generalized_mass, dtype=float))

    @property
    def stiffness_matrix(self) -> np.ndarray:
        return np.diag(np.asarray(self.generalized_mass) * np.asarray(self.omega) ** 2)

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.shapes.evaluate(x, y)


def beam_modes(beam: BeamModel, n_modes: int = 5) -> Modes:
    """Natural modes of the clamped beam: K φ = ω² M φ, mass-normalised, sign fixed so each
    mode's largest tip component (w or φ) is positive."""
    if int(n_modes) < 1:
        raise FlutterInputError(f"n_modes must be >= 1, got {n_modes}")
    M, K = assemble(beam)
    nm = min(int(n_modes), M.shape[0])
    lam, vec = scipy.linalg.eigh(K, M, subset_by_index=[0, nm - 1])
    if np.any(lam <= 0):
        raise FlutterInputError("beam has a non-positive eigenvalue: check stiffness inputs")
    nodal = np.vstack([np.zeros((3, nm)), vec])
    labels = []
    iw = np.array([d for d in range(M.shape[0]) if d % 3 != 2])
    ip = np.arange(2, M.shape[0], 3)
    for i in range(nm):
        v = vec[:, i]
        # kinetic-energy share decides the label: bending if the plunge DOFs dominate
        ew = float(v[iw] @ M[np.ix_(iw, iw)] @ v[iw])
        ep = float(v[ip] @ M[np.ix_(ip, ip)] @ v[ip])
        labels.append("bending" if ew >= ep else "torsion")
        tip_w, tip_phi = nodal[-3, i], nodal[-1, i]
        ref = tip_w if labels[-1] == "bending" else tip_phi
        if ref < 0:
            nodal[:, i] *= -1.0
    nb = nt = 0
    named = []
    for lab in labels:
        if lab == "bending":
            nb += 1
            named.append(f"bending {nb}")
        else:
            nt += 1
            named.append(f"torsion {nt}")
    return Modes(omega=np.sqrt(lam), generalized_mass=np.ones(nm), shapes=BeamShapes(beam, nodal),
                 labels=tuple(named))


def modes_from_arrays(frequencies_hz: np.ndarray, generalized_masses: np.ndarray, points: np.ndarray,
                      z: np.ndarray, dzdx: np.ndarray | None = None,
                      labels: tuple[str, ...] = ()) -> Modes:
    """Modes handed in directly: frequencies (Hz), generalised masses, shapes at points.

    ``points`` is (n_points, 2) planform (x, y); ``z`` (and optionally ``dzdx``) are
    (n_modes, n_points)."""
    f = np.asarray(frequencies_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise FlutterInputError(f"frequencies_hz must be finite and > 0 (Hz), got {f.tolist()}")
    pts = np.asarray(points, dtype=float)
    zz = np.atleast_2d(np.asarray(z, dtype=float))
    if pts.ndim != 2 or pts.shape[1] != 2 or zz.shape != (f.size, pts.shape[0]):
        raise FlutterInputError(
            f"points must be (n_points, 2) and z (n_modes, n_points) = ({f.size}, {pts.shape[0]}); "
            f"got points {pts.shape}, z {zz.shape}")
    shapes = TabulatedShapes(points=pts, z=zz, dzdx=None if dzdx is None else np.atleast_2d(dzdx))
    return Modes(omega=2 * math.pi * f, generalized_mass=np.asarray(generalized_masses, dtype=float),
                 shapes=shapes, labels=tuple(labels) or tuple(f"mode {i + 1}" for i in range(f.size)))


def root_bending_moment(shapes: BeamShapes) -> np.ndarray:
    """Root bending moment of each mode per unit modal coordinate (N·m), by the mode-
    displacement method: the elastic moment EI w'' carried by the first element,

        M_root,i = [k_b,e0 u_e0,i]_moment at the root node,

    the exact nodal reaction of the clamped finite-element beam.  Positive when the beam
    bends upwards (tip up)."""
    beam = shapes.beam
    h = beam.nodes[1] - beam.nodes[0]
    _, _, d2n = _hermite(_GAUSS_S, h)
    kb = beam.EI[0] * (d2n * (_GAUSS_W * h)) @ d2n.T
    ue = shapes.nodal[[0, 1, 3, 4]]
    return -(kb @ ue)[1]
