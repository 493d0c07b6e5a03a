"""Flutter analysis: dynamic-pressure root loci and the flutter point, by two methods.

* Root locus (``method="rfa"``): eigenvalues of the paper's state matrix (Eq. 12) as the
  dynamic pressure grows, either at the wind-tunnel match point (fixed Mach and airspeed,
  density varied: the paper's Figs. 3–4) or at fixed density with the airspeed varied.
  The flutter point is the lowest q̄ at which an oscillatory (aeroelastic) root crosses
  into the right half plane; real roots, among them the aerodynamic lag roots, are
  excluded.  Found by bracketing on a grid and Brent's method on max Re λ.
* p-k (``method="pk"``): the frequency-domain solution on the tabulated aerodynamics with
  no rational fit (the paper's "conventional" analysis): for each branch, solve
  det[M s² + K - q̄ Q_hh(ik)] = 0 with k = Im(s) b/U iterated to convergence.  At the
  flutter point Re s = 0, where the p-k solution is exact.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from flutter_env._validate import FlutterInputError, check_range
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.minimum_state import MinimumStateFit, minimum_state_space
from flutter_env.aeroelastic.rfa import RogerFit
from flutter_env.aeroelastic.statespace import StructuralModel, paper_state_space, roger_state_space


@dataclass(frozen=True)
class FlutterPoint:
    """The open-loop flutter point: dynamic pressure (Pa), frequency (rad/s), reduced
    frequency ω b/U, airspeed (m/s), density (kg/m³)."""

    qbar: float
    omega: float
    k_reduced: float
    velocity: float
    density: float
    method: str
    sweep: str

    def as_dict(self) -> dict:
        return asdict(self)


def oscillatory(eigs: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """Roots with a non-zero imaginary part (aeroelastic modes); lag roots are real."""
    eigs = np.asarray(eigs)
    return eigs[np.abs(eigs.imag) > tol * np.maximum(1.0, np.abs(eigs))]


def _flow(sweep: str, value: float, qbar: float) -> tuple[float, float]:
    """(velocity, density) at dynamic pressure qbar with ``value`` the fixed quantity."""
    if sweep == "density":
        return value, 2.0 * qbar / value**2
    if sweep == "velocity":
        return math.sqrt(2.0 * qbar / value), value
    raise FlutterInputError(f"sweep must be 'density' or 'velocity', got {sweep!r}")


def system_eigenvalues(structure: StructuralModel, fit: RogerFit, velocity: float, density: float,
                       form: str = "paper") -> np.ndarray:
    """Open-loop eigenvalues (1/s) of the (2 + n_lags) n-state model at (U, ρ); the paper's
    form for one lag, the augmented Roger form otherwise."""
    if isinstance(fit, MinimumStateFit):
        return minimum_state_space(structure, fit, velocity, density).eigenvalues()
    if form == "paper" and fit.n_lags == 1:
        ss = paper_state_space(structure, fit, velocity, density)
    else:
        ss = roger_state_space(structure, fit, velocity, density, inputs="quasi-steady")
    return ss.eigenvalues()


def root_locus(structure: StructuralModel, fit: RogerFit, qbars: np.ndarray, *, velocity: float | None = None,
               density: float | None = None) -> np.ndarray:
    """Eigenvalues at each dynamic pressure, (nq, 3n), each row sorted by imaginary part.

    Give ``velocity`` for the match-point sweep (density varied) or ``density`` for the
    airspeed sweep."""
    sweep, fixed = _sweep_args(velocity, density)
    out = []
    for q in np.asarray(qbars, dtype=float):
        U, rho = _flow(sweep, fixed, max(q, 1e-12))
        e = system_eigenvalues(structure, fit, U, rho)
        out.append(e[np.lexsort((e.real, e.imag))])
    return np.array(out)


#: the airspeeds and densities a flutter sweep may hold fixed (a smaller airspeed's q̄ = ½ρU²
#: loses its precision; Mach 0.05 at the stratosphere's 295 m/s is 14.8 m/s)
VELOCITY_MIN, VELOCITY_MAX = 0.1, 3000.0
DENSITY_MIN, DENSITY_MAX = 0.0, 100.0


def _sweep_args(velocity: float | None, density: float | None) -> tuple[str, float]:
    if (velocity is None) == (density is None):
        raise FlutterInputError("give exactly one of velocity (match-point sweep) or density (airspeed sweep)")
    if velocity is not None:  # a match-point airspeed (a wing's is Mach x its speed of sound)
        return "density", check_range("velocity", velocity, VELOCITY_MIN, VELOCITY_MAX, unit="m/s")
    return "velocity", check_range("density", density, DENSITY_MIN, DENSITY_MAX, low_open=True, unit="kg/m^3")


def _find_crossing(g, q_start: float, n_grid: int = 120, max_doublings: int = 40) -> tuple[float, float]:
    """Bracket [q_lo, q_hi] of the first sign change of g from < 0 to >= 0 above 0."""
    q_hi = q_start
    for _ in range(max_doublings):
        if g(q_hi) >= 0.0:
            break
        q_hi *= 2.0
    else:
        raise FlutterInputError(f"no flutter exists in the searched range: the wing is stable from q̄ = "
                                f"{q_start:.4g} Pa up to {q_hi:.4g} Pa (the search's ceiling)")
    grid = np.linspace(q_hi / n_grid, q_hi, n_grid)
    vals = [g(q) for q in grid]
    if vals[0] >= 0.0:
        raise FlutterInputError(f"already unstable at the lowest q̄ examined ({grid[0]:.4g} Pa)")
    for i in range(1, n_grid):
        if vals[i] >= 0.0:
            return float(grid[i - 1]), float(grid[i])
    raise FlutterInputError("flutter bracket lost")  # g(q_hi) >= 0 guarantees a crossing


def _reference_qbar(structure: StructuralModel, stiffness_over_aero: np.ndarray) -> float:
    """A dynamic pressure on the scale of the problem: the structure's stiffness over the
    steady aerodynamic stiffness."""
    kmax = float(np.max(np.abs(np.diag(structure.K))))
    amax = float(np.max(np.abs(stiffness_over_aero))) or 1.0
    return 0.05 * kmax / amax


def flutter_rfa(structure: StructuralModel, fit: RogerFit, *, velocity: float | None = None,
                density: float | None = None, q_start: float | None = None) -> FlutterPoint:
    """Flutter point from the root locus of the rational-fit state space."""
    sweep, fixed = _sweep_args(velocity, density)

    def crit(q: float) -> tuple[float, complex]:
        U, rho = _flow(sweep, fixed, q)
        e = oscillatory(system_eigenvalues(structure, fit, U, rho))
        i = int(np.argmax(e.real))
        return float(e[i].real), complex(e[i])

    q0 = q_start or _reference_qbar(structure, fit.motion(0))
    lo, hi = _find_crossing(lambda q: crit(q)[0], q0)
    qf = brentq(lambda q: crit(q)[0], lo, hi, xtol=1e-10 * hi, rtol=1e-12)
    lam = crit(qf)[1]
    U, rho = _flow(sweep, fixed, qf)
    om = abs(lam.imag)
    return FlutterPoint(qbar=qf, omega=om, k_reduced=om * fit.b_ref / U, velocity=U, density=rho,
                        method="rfa", sweep=sweep)


def pk_roots(structure: StructuralModel, tables: AeroTables, velocity: float, density: float,
             guesses: np.ndarray | None = None, tol: float = 1e-10, max_iter: int = 200) -> np.ndarray:
    """p-k roots s (1/s), one per structural branch, converged so that k = Im(s) b/U."""
    U, rho = velocity, density
    n = structure.n
    qb = 0.5 * rho * U * U
    b = tables.b_ref
    kmax = float(tables.k_reduced[-1])
    Minv = np.linalg.inv(structure.M)
    if guesses is None:
        guesses = 1j * structure.natural_frequencies
    roots = np.array(guesses, dtype=complex)
    for r in range(roots.size):
        s = roots[r]
        for _ in range(max_iter):
            k = min(max(abs(s.imag) * b / U, 1e-9), kmax)
            Q = tables.interpolate(k)[:, :n]
            A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ (structure.K - qb * Q), np.zeros((n, n))]])
            ev = np.linalg.eigvals(A)
            ev = ev[ev.imag >= 0]
            s_new = ev[np.argmin(np.abs(ev - s))]
            if abs(s_new - s) <= tol * max(1.0, abs(s)):
                s = s_new
                break
            s = s_new
        roots[r] = s
    return roots


def flutter_pk(structure: StructuralModel, tables: AeroTables, *, velocity: float | None = None,
               density: float | None = None, q_start: float | None = None) -> FlutterPoint:
    """Flutter point of the p-k solution on the tabulated aerodynamics."""
    sweep, fixed = _sweep_args(velocity, density)
    state = {"q": 0.0, "roots": None}

    def roots_at(q: float) -> np.ndarray:
        U, rho = _flow(sweep, fixed, q)
        guess = state["roots"] if state["roots"] is not None and abs(q - state["q"]) < 0.3 * max(q, 1e-9) else None
        r = pk_roots(structure, tables, U, rho, guess)
        state["q"], state["roots"] = q, r
        return r

    def g(q: float) -> float:
        return float(np.max(roots_at(q).real))

    q0 = q_start or _reference_qbar(structure, tables.Q_hh[0].real)
    lo, hi = _find_crossing(g, q0, n_grid=40)
    roots_at(lo)
    qf = brentq(g, lo, hi, xtol=1e-10 * hi, rtol=1e-12)
    r = roots_at(qf)
    s = r[int(np.argmax(r.real))]
    U, rho = _flow(sweep, fixed, qf)
    om = abs(s.imag)
    return FlutterPoint(qbar=qf, omega=om, k_reduced=om * tables.b_ref / U, velocity=U, density=rho,
                        method="pk", sweep=sweep)
