"""Roger's rational function approximation of the aerodynamic tables (the paper's Eq. 7).

    Q(p) ≈ A0 + A1 p + A2 p² + Σ_j A_{j+2} p / (p + β_j),      p = ik  (p = s b / U in time)

fitted element by element by linear least squares on the stacked real and imaginary
parts (Roger; Tiffany & Adams, NASA TP-2776):

    Re Q(k) = A0 - A2 k² + Σ_j A_{j+2} k² / (k² + β_j²)
    Im Q(k) = A1 k + Σ_j A_{j+2} k β_j / (k² + β_j²)

with A0 = Q(0) imposed by default (exact steady match), for the motion, control and gust
columns together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aero.tables import AeroTables


@dataclass(frozen=True, eq=False)
class RogerFit:
    """Fitted real coefficient matrices ``A`` (n_lags + 3, n, n + 2) for the columns
    [motion | control | gust], lag roots ``betas`` (reduced), and the fit's errors."""

    mach: float
    b_ref: float
    betas: np.ndarray
    A: np.ndarray
    k_fit: np.ndarray
    max_error: np.ndarray  # per element: max |fit - data| / max |data| over the fitted k

    @property
    def n_modes(self) -> int:
        return int(self.A.shape[1])

    @property
    def n_lags(self) -> int:
        return int(self.betas.size)

    def evaluate(self, p: np.ndarray | complex) -> np.ndarray:
        """Q(p) for complex p (array), (np, n, n + 2)."""
        p = np.atleast_1d(np.asarray(p, dtype=complex))
        out = self.A[0][None] + self.A[1][None] * p[:, None, None] + self.A[2][None] * (p**2)[:, None, None]
        for j, b in enumerate(self.betas):
            out = out + self.A[3 + j][None] * (p / (p + b))[:, None, None]
        return out

    def motion(self, i: int) -> np.ndarray:
        n = self.n_modes
        return self.A[i][:, :n]

    def control(self, i: int) -> np.ndarray:
        n = self.n_modes
        return self.A[i][:, n:n + 1]

    def gust(self, i: int) -> np.ndarray:
        n = self.n_modes
        return self.A[i][:, n + 1:n + 2]


def default_lags(n_lags: int, k_max: float, k_flutter: float | None = None) -> np.ndarray:
    """One lag: β = the flutter reduced frequency (the paper's choice) when given; several:
    Tiffany & Adams' spread β_j = 1.7 k_max (j / (n + 1))²."""
    if n_lags < 1:
        raise FlutterInputError(f"n_lags must be >= 1, got {n_lags}")
    if n_lags == 1 and k_flutter is not None:
        return np.array([check_positive("beta (flutter reduced frequency)", k_flutter)])
    j = np.arange(1, n_lags + 1)
    return 1.7 * k_max * (j / (n_lags + 1)) ** 2


def fit_roger(tables: AeroTables, betas: np.ndarray, *, match_steady: bool = True,
              weights: np.ndarray | None = None) -> RogerFit:
    """Least-squares Roger fit of every element of [Q_hh | Q_hd | Q_hg] (module docstring).

    Parameters
    ----------
    tables : AeroTables
        Tabulated Q(ik), including k = 0.
    betas : array
        Lag roots (reduced), each > 0.
    match_steady : bool
        Impose A0 = Q(0).
    weights : array, optional
        One weight per tabulated k for the least-squares rows.
    """
    betas = np.atleast_1d(np.asarray(betas, dtype=float))
    if betas.size < 1 or np.any(~np.isfinite(betas)) or np.any(betas <= 0):
        raise FlutterInputError(f"lag roots betas must be finite and > 0, got {betas.tolist()}")
    k = np.asarray(tables.k_reduced, dtype=float)
    data = tables.full()  # (nk, n, m)
    nk, n, m = data.shape
    nl = betas.size
    if 2 * nk < nl + 3:
        raise FlutterInputError(f"{nk} tabulated k cannot support {nl} lags: add k points")
    d = k[:, None] ** 2 + betas[None, :] ** 2
    re_rows = np.column_stack([np.ones(nk), np.zeros(nk), -k**2, k[:, None] ** 2 / d])
    im_rows = np.column_stack([np.zeros(nk), k, np.zeros(nk), k[:, None] * betas[None, :] / d])
    G = np.vstack([re_rows, im_rows])
    y = np.concatenate([data.real, data.imag], axis=0).reshape(2 * nk, n * m)
    wts = np.ones(nk) if weights is None else np.asarray(weights, dtype=float)
    W = np.concatenate([wts, wts])[:, None]
    if match_steady:
        A0 = data[0].real.reshape(-1)
        y = y - G[:, :1] * A0[None, :]
        sol, *_ = np.linalg.lstsq(W * G[:, 1:], W * y, rcond=None)
        coef = np.vstack([A0[None, :], sol])
    else:
        coef, *_ = np.linalg.lstsq(W * G, W * y, rcond=None)
    A = coef.reshape(nl + 3, n, m)
    fit = RogerFit(mach=tables.mach, b_ref=tables.b_ref, betas=betas, A=A, k_fit=k,
                   max_error=np.zeros((n, m)))
    model = fit.evaluate(1j * k)
    scale = np.max(np.abs(data), axis=0)
    err = np.max(np.abs(model - data), axis=0) / np.where(scale > 0, scale, 1.0)
    return RogerFit(mach=tables.mach, b_ref=tables.b_ref, betas=betas, A=A, k_fit=k, max_error=err)
