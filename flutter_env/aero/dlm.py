"""Doublet-lattice generalised forces through panelaero.

The full-span mirrored mesh is solved and reduced by hand for the symmetric case,
Q_sym = Q_RR + Q_RL (never panelaero's ``xz_symmetry=True``, which is wrong for k > 0;
panelaero's conventions).  The panel matrix Q_jj maps the normalwash w_j/U at the
3/4-chord points to pressure-coefficient jumps Δcp, whose force q̄ Δcp A acts upward at
the 1/4-chord points:

    Q_hh(k) = Φ_lᵀ diag(A) Q_jj (D1 + i k D2) Φ       with  w/U = -∂z/∂x - i (k/b) z
    Q_hd(k): the hinged surface, z = -(x - x_h) δ,     w/U = δ [1 + i (k/b)(x - x_h)]
    Q_hg(k): a vertical gust, w/U = (w_g/U) e^{-i (k/b) x}   (penetration delay)
"""

from __future__ import annotations

import numpy as np

from flutter_env._validate import check_array_finite, check_k_table, check_mach, check_positive
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.geometry import Mesh, full_span_aerogrid


def _import_dlm():
    # importing panelaero.DLM calls np.seterr(all='ignore') for the whole process
    saved = np.geterr()
    try:
        from panelaero import DLM
    finally:
        np.seterr(**saved)
    return DLM


def panel_aic(mesh: Mesh, mach: float, k_reduced: np.ndarray, b_ref: float) -> np.ndarray:
    """Symmetric panel matrices Q_jj(M, k) of the right half, (nk, n, n) complex.

    ``k_reduced`` is reduced (ω b_ref / U); panelaero takes ω/U, so k_reduced / b_ref is
    passed.  Raises for Mach >= 1 (panelaero would return NaN silently)."""
    mach = check_mach(mach)
    k = check_k_table(k_reduced)
    b_ref = check_positive("b_ref", b_ref, "m")
    DLM = _import_dlm()
    grid = full_span_aerogrid(mesh)
    with np.errstate(all="ignore"):  # the kernel's removable singularities are expected
        q = DLM.calc_Qjjs(grid, Ma=[mach], k=list(k / b_ref))[0]
    n = mesh.n
    qsym = q[:, :n, :n] + q[:, :n, n:]
    return check_array_finite("doublet-lattice panel matrix", qsym)


def modal_normalwash(mesh: Mesh, modes, k_reduced: np.ndarray, b_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Modal normalwash at the j points (nk, n_panels, n_modes) and displacement at l points."""
    zj, dzj = modes.evaluate(mesh.j[:, 0], mesh.j[:, 1])
    zl, _ = modes.evaluate(mesh.l[:, 0], mesh.l[:, 1])
    kd = np.asarray(k_reduced)[:, None, None] / b_ref
    w = -dzj.T[None] - 1j * kd * zj.T[None]
    return w, zl


def control_normalwash(mesh: Mesh, k_reduced: np.ndarray, b_ref: float) -> np.ndarray:
    """Normalwash per unit control rotation (trailing edge down), (nk, n_panels, 1)."""
    kd = np.asarray(k_reduced)[:, None] / b_ref
    arm = mesh.j[:, 0] - mesh.hinge_x
    w = np.where(mesh.on_surface[None, :], 1.0 + 1j * kd * arm[None, :], 0.0)
    return w[:, :, None]


def gust_normalwash(mesh: Mesh, k_reduced: np.ndarray, b_ref: float, x_ref: float = 0.0) -> np.ndarray:
    """Normalwash per unit w_g/U of a vertical gust with penetration delay, (nk, n_panels, 1)."""
    kd = np.asarray(k_reduced)[:, None] / b_ref
    return np.exp(-1j * kd * (mesh.j[None, :, 0] - x_ref))[:, :, None]


def generalized_forces(mesh: Mesh, aic: np.ndarray, modes, mach: float, k_reduced: np.ndarray,
                       b_ref: float) -> AeroTables:
    """Project the panel matrices onto the modes, the control surface and the gust."""
    w_h, zl = modal_normalwash(mesh, modes, k_reduced, b_ref)
    w_d = control_normalwash(mesh, k_reduced, b_ref)
    w_g = gust_normalwash(mesh, k_reduced, b_ref)
    w = np.concatenate([w_h, w_d, w_g], axis=2)
    dcp = aic @ w
    lhs = zl * mesh.area[None, :]
    Q = np.einsum("ip,kpc->kic", lhs, dcp)
    n = modes.n
    return AeroTables(mach=float(mach), k_reduced=np.asarray(k_reduced, dtype=float), b_ref=float(b_ref),
                      Q_hh=Q[:, :, :n], Q_hd=Q[:, :, n:n + 1], Q_hg=Q[:, :, n + 1:n + 2], method="dlm")


def lift_coefficient(mesh: Mesh, aic: np.ndarray, normalwash: np.ndarray) -> np.ndarray:
    """C_L of the half wing for a normalwash (n_panels,) at each k: Σ A Δcp / (S/2)."""
    dcp = aic @ normalwash
    return (dcp @ mesh.area) / mesh.area.sum()
