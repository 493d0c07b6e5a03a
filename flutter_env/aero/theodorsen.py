"""Exact two-dimensional unsteady aerodynamics of a thin aerofoil with a flap.

Theodorsen's function C(k) = H₁⁽²⁾(k) / (H₁⁽²⁾(k) + i H₀⁽²⁾(k)), Sears' function
S(k) = [J₀(k) - i J₁(k)] C(k) + i J₁(k), and Theodorsen's (NACA Report 496) lift and
moment for plunge h (down positive), pitch α (nose up) about the axis at ``a``
semichords aft of mid-chord, and flap rotation β (trailing edge down) hinged at ``c``
semichords aft of mid-chord.  Time convention e^{+iωt}, k = ω b / U.
"""

from __future__ import annotations

import numpy as np
import scipy.special as sp


def theodorsen(k: np.ndarray | float) -> np.ndarray:
    """C(k); C(0) = 1 (the k → 0 limit)."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    out = np.ones(k.shape, dtype=complex)
    nz = k > 0
    h1 = sp.hankel2(1, k[nz])
    h0 = sp.hankel2(0, k[nz])
    out[nz] = h1 / (h1 + 1j * h0)
    return out


def sears(k: np.ndarray | float) -> np.ndarray:
    """Sears' function referred to mid-chord; S(0) = 1."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    return (sp.j0(k) - 1j * sp.j1(k)) * theodorsen(k) + 1j * sp.j1(k)


def flap_coefficients(c: float) -> dict[str, float]:
    """Theodorsen's T-functions of the hinge position c (semichords aft of mid-chord)."""
    r = np.sqrt(1.0 - c * c)
    ac = np.arccos(c)
    return {
        "T1": -r * (2.0 + c * c) / 3.0 + c * ac,
        "T4": -ac + c * r,
        "T7": -(1.0 / 8.0 + c * c) * ac + c * r * (7.0 + 2.0 * c * c) / 8.0,
        "T8": -r * (2.0 * c * c + 1.0) / 3.0 + c * ac,
        "T10": r + ac,
        "T11": ac * (1.0 - 2.0 * c) + r * (2.0 - c),
    }


def section_coefficients(k: np.ndarray, a: float, c: float | None = None) -> np.ndarray:
    """Non-dimensional lift and moment per unit span, divided by q̄ = ½ρU².

    Returns (nk, 2, 3): rows [L/(q̄ b), M/(q̄ b²)], columns per unit [h/b, α, β], with L
    up and M nose up about the axis at a.  From Theodorsen with s = i k U / b:

        L = πρb²(ḧ + Uα̇ - baα̈ - (U/π)T4 β̇ - (b/π)T1 β̈) + 2πρUb C(k) W
        M = πρb²(baḧ - Ub(½-a)α̇ - b²(⅛+a²)α̈ - (U²/π)(T4+T10)β
               + (Ub/π)(-T1+T8+(c-a)T4-½T11)β̇ + (b²/π)(T7+(c-a)T1)β̈) + 2πρUb²(a+½)C(k) W
        W = Uα + ḣ + b(½-a)α̇ + (U/π)T10 β + (b/2π)T11 β̇
    """
    k = np.atleast_1d(np.asarray(k, dtype=float))
    C = theodorsen(k)
    ik = 1j * k
    s2 = ik * ik
    out = np.zeros((k.size, 2, 3), dtype=complex)
    # W / U per unit h/b, α, β
    W = np.stack([ik, 1.0 + (0.5 - a) * ik, np.zeros_like(ik)], axis=-1)
    if c is not None:
        T = flap_coefficients(c)
        W[:, 2] = T["T10"] / np.pi + T["T11"] / (2 * np.pi) * ik
    # noncirculatory parts / (q̄ b) resp. (q̄ b²):  πρb² X / (½ρU²) = 2π b² X / U²
    Lnc = np.stack([s2, ik - a * s2, np.zeros_like(ik)], axis=-1)
    Mnc = np.stack([a * s2, -(0.5 - a) * ik - (1.0 / 8.0 + a * a) * s2, np.zeros_like(ik)], axis=-1)
    if c is not None:
        Lnc[:, 2] = -T["T4"] / np.pi * ik - T["T1"] / np.pi * s2
        Mnc[:, 2] = (-(T["T4"] + T["T10"]) / np.pi
                     + (-T["T1"] + T["T8"] + (c - a) * T["T4"] - 0.5 * T["T11"]) / np.pi * ik
                     + (T["T7"] + (c - a) * T["T1"]) / np.pi * s2)
    out[:, 0, :] = 2 * np.pi * Lnc + 4 * np.pi * C[:, None] * W
    out[:, 1, :] = 2 * np.pi * Mnc + 4 * np.pi * (a + 0.5) * C[:, None] * W
    return out
