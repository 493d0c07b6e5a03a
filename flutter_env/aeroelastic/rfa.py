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
    coef, _ = _least_squares(k, data, betas, match_steady, weights)
    A = coef.reshape(nl + 3, n, m)
    fit = RogerFit(mach=tables.mach, b_ref=tables.b_ref, betas=betas, A=A, k_fit=k,
                   max_error=np.zeros((n, m)))
    err = relative_errors(fit.evaluate(1j * k), data)
    return RogerFit(mach=tables.mach, b_ref=tables.b_ref, betas=betas, A=A, k_fit=k, max_error=err)


def _least_squares(k: np.ndarray, data: np.ndarray, betas: np.ndarray, match_steady: bool,
                   weights: np.ndarray | None, scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(coefficients (nl + 3, n m), weighted residual sum of squares) of the module docstring's
    linear problem for lag roots ``betas``; ``scale`` divides each element's rows (its own
    magnitude: every element weighs alike in the residual, not only in the solution)."""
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
        r = W * (y - G[:, 1:] @ sol)
    else:
        coef, *_ = np.linalg.lstsq(W * G, W * y, rcond=None)
        r = W * (y - G @ coef)
    if scale is not None:
        r = r / scale.reshape(1, -1)
    return coef, float(np.sum(r * r))


def element_scale(data: np.ndarray) -> np.ndarray:
    """Each element's largest |Q| over the tabulated k, floored at 1e-3 of the largest (the
    divisor that makes every element weigh alike in a fit's residual)."""
    s = np.max(np.abs(data), axis=0)
    return np.maximum(s, 1e-3 * s.max())


def relative_errors(model: np.ndarray, data: np.ndarray) -> np.ndarray:
    """Per element: max |fit - data| over the tabulated k, over the element's largest |data|."""
    scale = np.max(np.abs(data), axis=0)
    return np.max(np.abs(model - data), axis=0) / np.where(scale > 0, scale, 1.0)


#: the most lags a Roger fit may have, and the most aerodynamic states of a minimum-state fit
MAX_LAGS = 8
MAX_STATES = 24


def parse_rfa(rfa: str | None) -> tuple[str, int] | None:
    """``'roger-N'`` (N lags, 1 <= N <= MAX_LAGS) as ('roger', N), ``'ms-M'`` (Karpel's
    minimum-state form, M aerodynamic states, 1 <= M <= MAX_STATES) as ('ms', M); None: the
    wing's own default."""
    if rfa is None:
        return None
    head, _, n = str(rfa).partition("-")
    top = {"roger": MAX_LAGS, "ms": MAX_STATES}.get(head)
    if top is None or not n.isdigit() or not 1 <= int(n) <= top:
        raise FlutterInputError(f"rfa must be 'roger-N' with N lags in [1, {MAX_LAGS}] (roger-1: the paper's one lag "
                                f"at the flutter reduced frequency) or 'ms-M' with M aerodynamic states in "
                                f"[1, {MAX_STATES}], got {rfa!r}")
    return head, int(n)


def optimal_lags(tables: AeroTables, n_lags: int, weights: np.ndarray | None = None,
                 match_steady: bool = True) -> np.ndarray:
    """Lag roots β (increasing) that minimise the fit's weighted residual, each element's rows
    divided by its largest |Q| (variable projection: the coefficients are linear in the data for
    given β, so only β is searched): Nelder–Mead on log β from Tiffany & Adams' spread, β kept
    within [k_1 / 4, 4 k_max] (k_1 the smallest tabulated k > 0)."""
    from scipy.optimize import minimize

    if n_lags < 1 or n_lags > MAX_LAGS:
        raise FlutterInputError(f"n_lags must be in [1, {MAX_LAGS}], got {n_lags}")
    k = np.asarray(tables.k_reduced, dtype=float)
    data = tables.full()
    scale = element_scale(data).reshape(-1)
    lo, hi = np.log(k[k > 0].min() / 4.0), np.log(4.0 * k.max())

    def roots(x: np.ndarray) -> np.ndarray:
        """β_1 = exp(x_1) in the band, β_j = β_{j-1} (LAG_RATIO + exp(x_j)): increasing and
        apart (coincident roots make a degenerate fit of large opposite terms)."""
        steps = LAG_RATIO + np.exp(np.minimum(x[1:], 5.0))
        b = np.exp(np.clip(x[0], lo, hi)) * np.cumprod(np.concatenate([[1.0], steps]))
        return np.minimum(b, np.exp(hi) * LAG_RATIO ** np.arange(x.size))

    def cost(x: np.ndarray) -> float:
        return _least_squares(k, data, roots(x), match_steady, weights, scale)[1]

    b0 = default_lags(n_lags, float(k.max()))
    x0 = np.concatenate([[np.log(b0[0])], np.log(np.maximum(b0[1:] / b0[:-1] - LAG_RATIO, 1e-3))])
    best = minimize(cost, x0, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-14, "maxiter": 2000 * n_lags})
    return roots(best.x)


#: the least ratio of one optimised lag root to the next
LAG_RATIO = 1.5
