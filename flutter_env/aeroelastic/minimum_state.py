"""Karpel's minimum-state rational approximation of the aerodynamic tables (Karpel 1982;
Tiffany & Adams, NASA TP-2776):

    Q(p) ≈ A0 + A1 p + A2 p² + D (p I + B)⁻¹ E p,      p = ik,  B = diag(β_1 … β_m)

for the columns [motion | control | gust] together: m aerodynamic states in all, not one set
per mode as in Roger's form (which is the special case D = [I … I], E = the stacked lag
matrices, m = n × lags).  For given β the fit is bilinear in D and E; it is solved by
alternating linear least squares (E with D fixed, column by column; D with E fixed, row by
row; A1 and A2 with each), every element's rows divided by its largest |Q| and A0 = Q(0)
imposed, and β is searched by Nelder–Mead on log β around a geometric spread over the
tabulated k.  In time (p = sτ, τ = b/U) the aerodynamic states obey

    ẋ_a = -(B/τ) x_a + E_q q̇,      forces q̄ [A0 q + τ A1 q̇ + τ² A2 q̈ + D x_a].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.rfa import MAX_STATES, _least_squares, element_scale, relative_errors
from flutter_env.aeroelastic.statespace import StateSpace, StructuralModel


@dataclass(frozen=True, eq=False)
class MinimumStateFit:
    """A0, A1, A2 as ``A`` (3, n, n + 2), ``D`` (n, m), ``E`` (m, n + 2), roots ``betas``
    (m, reduced), and the fit's errors (per element, over the fitted k, of its largest |Q|)."""

    mach: float
    b_ref: float
    betas: np.ndarray
    A: np.ndarray
    D: np.ndarray
    E: np.ndarray
    k_fit: np.ndarray
    max_error: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.A.shape[1])

    @property
    def n_states(self) -> int:
        """Aerodynamic states m."""
        return int(self.betas.size)

    def evaluate(self, p: np.ndarray | complex) -> np.ndarray:
        """Q(p) for complex p (array), (np, n, n + 2)."""
        return _value(self.A, self.D, self.E, self.betas, p)

    def motion(self, i: int) -> np.ndarray:
        return self.A[i][:, :self.n_modes]


def _value(A: np.ndarray, D: np.ndarray, E: np.ndarray, betas: np.ndarray, p) -> np.ndarray:
    """Q(p) of the module docstring's form, (np, n, n + 2)."""
    p = np.atleast_1d(np.asarray(p, dtype=complex))
    t = p[:, None] / (p[:, None] + betas[None, :])
    lag = np.einsum("rj,lj,jc->lrc", D, t, E)
    return A[0][None] + A[1][None] * p[:, None, None] + A[2][None] * (p**2)[:, None, None] + lag


def _solve(G: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Real least squares of the complex rows G u = y (stacked real and imaginary parts)."""
    sol, *_ = np.linalg.lstsq(np.vstack([G.real, G.imag]), np.concatenate([y.real, y.imag]), rcond=None)
    return sol


def _alternate(k: np.ndarray, data: np.ndarray, w: np.ndarray, betas: np.ndarray, iterations: int,
               D: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A, D, E, weighted residual) for fixed ``betas``: alternating least squares (module docstring).

    ``w`` (nk, n, c): each residual's weight (the k weight over the element's scale)."""
    nk, n, c = data.shape
    m = betas.size
    p = 1j * k
    t = p[:, None] / (p[:, None] + betas[None, :])  # (nk, m)
    Y = data - data[0].real[None]  # A0 = Q(0)
    if D is None:  # Roger's fit on the same roots, each lag matrix's leading singular pair
        coef, _ = _least_squares(k, data, betas, True, w[:, 0, 0] * 0 + 1.0)
        lags = coef[3:].reshape(m, n, c)
        D = np.stack([np.linalg.svd(L)[0][:, 0] * np.linalg.svd(L)[1][0] for L in lags], axis=1)
    A1, A2, E = np.zeros((n, c)), np.zeros((n, c)), np.zeros((m, c))
    for _ in range(iterations):
        for col in range(c):  # E, A1, A2 column by column, D fixed
            G = np.zeros((nk, n, 2 * n + m), dtype=complex)
            G[:, np.arange(n), np.arange(n)] = p[:, None]
            G[:, np.arange(n), n + np.arange(n)] = -(k**2)[:, None]
            G[:, :, 2 * n:] = D[None, :, :] * t[:, None, :]
            ww = w[:, :, col][..., None]
            u = _solve((ww * G).reshape(nk * n, -1), (w[:, :, col] * Y[:, :, col]).reshape(-1))
            A1[:, col], A2[:, col], E[:, col] = u[:n], u[n:2 * n], u[2 * n:]
        for r in range(n):  # D, A1, A2 row by row, E fixed
            G = np.zeros((nk, c, 2 * c + m), dtype=complex)
            G[:, np.arange(c), np.arange(c)] = p[:, None]
            G[:, np.arange(c), c + np.arange(c)] = -(k**2)[:, None]
            G[:, :, 2 * c:] = (t[:, :, None] * E[None, :, :]).transpose(0, 2, 1)
            ww = w[:, r, :][..., None]
            u = _solve((ww * G).reshape(nk * c, -1), (w[:, r, :] * Y[:, r, :]).reshape(-1))
            A1[r], A2[r], D[r] = u[:c], u[c:2 * c], u[2 * c:]
        norm = np.maximum(np.linalg.norm(E, axis=1), 1e-300)  # D E is unchanged by D T, T⁻¹ E
        E, D = E / norm[:, None], D * norm[None, :]
    model = np.einsum("rj,lj,jc->lrc", D, t, E) + p[:, None, None] * A1 - (k**2)[:, None, None] * A2
    res = w * (model - Y)
    A = np.stack([data[0].real, A1, A2])
    return A, D, E, float(np.sum(np.abs(res) ** 2))


def flutter_weights(k: np.ndarray, k_flutter: float) -> np.ndarray:
    """One weight per tabulated k, w = 1 / (1 + (k / 2k_F)²): the fit's errors weigh most up to
    about twice the flutter reduced frequency and fall off above it."""
    if not (np.isfinite(k_flutter) and k_flutter > 0):
        raise FlutterInputError(f"k_flutter must be finite and > 0, got {k_flutter!r}")
    k = np.asarray(k, dtype=float)
    return 1.0 / (1.0 + (k / (2.0 * k_flutter)) ** 2)


def fit_minimum_state(tables: AeroTables, n_states: int, *, betas: np.ndarray | None = None,
                      weights: np.ndarray | None = None, iterations: int = 40,
                      search_evaluations: int = 300) -> MinimumStateFit:
    """Minimum-state fit with ``n_states`` aerodynamic states (module docstring): the roots
    ``betas`` as given, else searched (``search_evaluations`` Nelder–Mead steps on log β, each
    an alternating solve of ``iterations`` sweeps, from a geometric spread over [k_1/2, 2 k_max],
    k_1 the smallest tabulated k > 0); ``weights`` one per tabulated k."""
    from scipy.optimize import minimize

    if isinstance(n_states, bool) or not isinstance(n_states, (int, np.integer)) or not 1 <= n_states <= MAX_STATES:
        raise FlutterInputError(f"n_states must be an integer in [1, {MAX_STATES}], got {n_states!r}")
    k = np.asarray(tables.k_reduced, dtype=float)
    data = tables.full()
    nk, n, c = data.shape
    if 2 * (nk - 1) * n < 2 * n + n_states:
        raise FlutterInputError(f"{nk} tabulated k cannot support {n_states} aerodynamic states: add k points")
    wk = np.ones(nk) if weights is None else np.asarray(weights, dtype=float)
    w = wk[:, None, None] / element_scale(data)[None]
    if betas is None:
        kpos = k[k > 0]
        g0 = np.geomspace(kpos.min() / 2.0, 2.0 * k.max(), n_states)
        lo, hi = np.log(kpos.min() / 8.0), np.log(8.0 * k.max())
        best = minimize(lambda x: _alternate(k, data, w, np.exp(np.clip(x, lo, hi)), iterations)[3], np.log(g0),
                        method="Nelder-Mead", options={"maxfev": int(search_evaluations), "xatol": 1e-4,
                                                       "fatol": 1e-12})
        betas = np.exp(np.clip(best.x, lo, hi))
    betas = np.sort(np.asarray(betas, dtype=float))
    if betas.size != n_states or np.any(~np.isfinite(betas)) or np.any(betas <= 0):
        raise FlutterInputError(f"betas must be {n_states} finite roots > 0, got {betas.tolist()}")
    A, D, E, _ = _alternate(k, data, w, betas, 4 * iterations)
    return MinimumStateFit(mach=tables.mach, b_ref=tables.b_ref, betas=betas, A=A, D=D, E=E, k_fit=k,
                           max_error=relative_errors(_value(A, D, E, betas, 1j * k), data))


def minimum_state_space(structure: StructuralModel, fit: MinimumStateFit, velocity: float,
                        density: float) -> StateSpace:
    """X = [q, q̇, x_a] (module docstring), the steady control and gust forces acting directly
    (the open-loop flutter point needs only the motion columns)."""
    U, rho = float(velocity), float(density)
    if not (U > 0 and rho > 0):
        raise FlutterInputError(f"velocity and density must be > 0, got {U!r} m/s, {rho!r} kg/m^3")
    n, m = structure.n, fit.n_states
    qb = 0.5 * rho * U * U
    tau = fit.b_ref / U
    inv = np.linalg.inv(structure.M - qb * tau**2 * fit.motion(2))
    N = 2 * n + m
    A = np.zeros((N, N))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -inv @ (structure.K - qb * fit.motion(0))
    A[n:2 * n, n:2 * n] = inv @ (qb * tau * fit.motion(1))
    A[n:2 * n, 2 * n:] = qb * inv @ fit.D
    A[2 * n:, 2 * n:] = -np.diag(fit.betas / tau)
    A[2 * n:, n:2 * n] = fit.E[:, :n]
    B = np.zeros((N, 1))
    H = np.zeros((N, 1))
    B[n:2 * n] = inv @ (qb * fit.A[0][:, n:n + 1])
    H[n:2 * n] = inv @ (qb / U * fit.A[0][:, n + 1:n + 2])
    return StateSpace(A=A, B=B, H=H, n=n, form="minimum-state", velocity=U, density=rho)
