"""Strip theory with exact two-dimensional (Theodorsen / Sears) aerodynamics.

Each streamwise strip at span station y, semichord b(y) and local reduced frequency
k_y = k b(y) / b_ref, moves rigidly: plunge of the mid-chord h = -z(x_m, y) (down) and
pitch α = -∂z/∂x (nose up).  Forces are the section lift L and mid-chord moment M of
:func:`flutter_env.aero.theodorsen.section_coefficients` (a = 0); the generalised
force on mode i is the virtual work Q_i = ∫ (z_i L + α_i M) dy by Gauss–Legendre
quadrature along the span.  The gust lift is Sears' L = 2πρUb S(k_y) w_g(x_m), delayed
by e^{-i (k/b_ref) x_m}, acting at the quarter chord.  Incompressible (the Mach number
is recorded only).
"""

from __future__ import annotations

import numpy as np

from flutter_env._validate import check_k_table, check_mach, check_positive
from flutter_env.aero.tables import AeroTables
from flutter_env.aero.theodorsen import sears, section_coefficients
from flutter_env.aeroelastic.geometry import ControlSurface, Planform


def _strip_forces(planform: Planform, modes, y: np.ndarray, wts: np.ndarray, k: np.ndarray, b_ref: float,
                  hinge_c: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    b = 0.5 * planform.chord(y)
    xm = planform.x_at(y, 0.5)
    z, dz = modes.evaluate(xm, y)  # (n, ny)
    h_over_b = -z / b
    alpha = -dz
    n = z.shape[0]
    Qhh = np.zeros((k.size, n, n), dtype=complex)
    Qhd = np.zeros((k.size, n, 1), dtype=complex)
    Qhg = np.zeros((k.size, n, 1), dtype=complex)
    for p in range(y.size):
        kl = k * b[p] / b_ref
        coef = section_coefficients(kl, 0.0, hinge_c)  # (nk, 2, 3)
        Lq = b[p] * (coef[:, 0, 0:1] * h_over_b[:, p][None] + coef[:, 0, 1:2] * alpha[:, p][None])
        Mq = b[p] ** 2 * (coef[:, 1, 0:1] * h_over_b[:, p][None] + coef[:, 1, 1:2] * alpha[:, p][None])
        Qhh += wts[p] * (z[:, p][None, :, None] * Lq[:, None, :] + alpha[:, p][None, :, None] * Mq[:, None, :])
        if hinge_c is not None:
            Ld = b[p] * coef[:, 0, 2]
            Md = b[p] ** 2 * coef[:, 1, 2]
            Qhd[:, :, 0] += wts[p] * (z[:, p][None] * Ld[:, None] + alpha[:, p][None] * Md[:, None])
        S = sears(kl) * np.exp(-1j * k / b_ref * xm[p])
        Lg = 4 * np.pi * b[p] * S
        Mg = 2 * np.pi * b[p] ** 2 * S
        Qhg[:, :, 0] += wts[p] * (z[:, p][None] * Lg[:, None] + alpha[:, p][None] * Mg[:, None])
    return Qhh, Qhd, Qhg


def strip_tables(planform: Planform, modes, mach: float, k_reduced: np.ndarray, b_ref: float,
                 control: ControlSurface | None = None, n_strips: int = 40) -> AeroTables:
    """Strip-theory tables Q_hh, Q_hd, Q_hg (see the module docstring)."""
    mach = check_mach(mach)
    k = check_k_table(k_reduced)
    b_ref = check_positive("b_ref", b_ref, "m")
    g, w = np.polynomial.legendre.leggauss(int(n_strips))
    s = planform.semispan
    y = 0.5 * s * (g + 1.0)
    Qhh, _, Qhg = _strip_forces(planform, modes, y, 0.5 * s * w, k, b_ref, None)
    Qhd = np.zeros_like(Qhg)
    if control is not None:
        y0, y1 = control.span_start * s, control.span_end * s
        yc = y0 + 0.5 * (y1 - y0) * (g + 1.0)
        _, Qhd, _ = _strip_forces(planform, modes, yc, 0.5 * (y1 - y0) * w, k, b_ref,
                                  2.0 * control.hinge_fraction - 1.0)
    return AeroTables(mach=mach, k_reduced=k, b_ref=b_ref, Q_hh=Qhh, Q_hd=Qhd, Q_hg=Qhg, method="strip")
