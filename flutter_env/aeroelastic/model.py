"""The assembled aeroelastic model of one wing at one Mach number.

wing → modes → aerodynamic tables → Roger fit (β = open-loop flutter reduced frequency,
found by iteration) → state space.  Each step is a plain frozen object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.flutter import FlutterPoint, flutter_pk, flutter_rfa
from flutter_env.aeroelastic.rfa import RogerFit, default_lags, fit_roger
from flutter_env.aeroelastic.statespace import (
    StateSpace,
    StructuralModel,
    lag_state_space,
    paper_state_space,
    roger_state_space,
)


@dataclass(frozen=True, eq=False)
class AeroelasticModel:
    """Structure, tables and rational fit at one Mach number.

    ``velocity`` is the match-point airspeed (m/s) at which density is varied for the
    paper's root loci; ``sweep`` says whether the wing's flutter is sought by varying
    density at that airspeed ("density") or airspeed at ``density`` ("velocity")."""

    wing: str
    mach: float
    structure: StructuralModel
    tables: AeroTables
    fit: RogerFit
    velocity: float | None
    density: float | None
    sweep: str

    @property
    def n_modes(self) -> int:
        return self.structure.n

    @property
    def b_ref(self) -> float:
        return self.tables.b_ref

    def sweep_kwargs(self) -> dict:
        return {"velocity": self.velocity} if self.sweep == "density" else {"density": self.density}

    def flow_at(self, qbar: float) -> tuple[float, float]:
        """(velocity, density) at dynamic pressure ``qbar`` on the wing's sweep."""
        q = check_positive("qbar", qbar, "Pa")
        if self.sweep == "density":
            return self.velocity, 2.0 * q / self.velocity**2
        return float(np.sqrt(2.0 * q / self.density)), self.density

    def state_space(self, qbar: float, form: str = "paper") -> StateSpace:
        """The state space at ``qbar``: 'paper' the layout [q, q̇, q̈(, lag states)], 'roger' the
        augmented [q, q̇, x_a]; the inputs through the lag nearest the open-loop flutter reduced
        frequency (the paper's β = k_F; the only lag of a one-lag fit)."""
        U, rho = self.flow_at(qbar)
        if form not in ("paper", "roger"):
            raise FlutterInputError(f"form must be 'paper' or 'roger', got {form!r}")
        if not hasattr(self.fit, "n_lags"):
            raise FlutterInputError("rfa: the plant and the laws need a Roger fit ('roger-N'); a minimum-state fit "
                                    "('ms-M') gives the flutter analysis only (flutter_env.aeroelastic.minimum_state)")
        if self.fit.n_lags == 1:
            return (paper_state_space if form == "paper" else roger_state_space)(self.structure, self.fit, U, rho)
        j = self.input_lag
        if form == "paper":
            return lag_state_space(self.structure, self.fit, U, rho, input_lag=j)
        return roger_state_space(self.structure, self.fit, U, rho, input_lag=j)

    @property
    def input_lag(self) -> int:
        """Index of the lag root nearest the open-loop flutter reduced frequency (0 for one lag)."""
        if self.fit.n_lags == 1:
            return 0
        return int(np.argmin(np.abs(np.log(self.fit.betas / self.flutter().k_reduced))))

    def flutter(self, method: str = "rfa") -> FlutterPoint:
        """The open-loop flutter point by the root locus of the fit ('rfa') or p-k on the tables
        ('pk'); computed once per model and method (a randomised environment asks at every
        reset: 60 ms each before it was kept)."""
        cache = self.__dict__.setdefault("_flutter", {})  # frozen fields; the cache is not one
        if method not in cache:
            if method == "rfa":
                cache[method] = flutter_rfa(self.structure, self.fit, **self.sweep_kwargs())
            elif method == "pk":
                cache[method] = flutter_pk(self.structure, self.tables, **self.sweep_kwargs())
            else:
                raise FlutterInputError(f"method must be 'rfa' or 'pk', got {method!r}")
        return cache[method]


def fit_at_flutter(structure: StructuralModel, tables: AeroTables, sweep_kwargs: dict, n_lags: int = 1,
                   tol: float = 1e-5, max_iter: int = 8, k_start: float | None = None,
                   weights: np.ndarray | None = None) -> tuple[RogerFit, FlutterPoint]:
    """One-lag Roger fit with β equal to the open-loop flutter reduced frequency.

    Starts from the p-k flutter reduced frequency (or ``k_start``), then repeats fit → root-locus flutter
    → β = k_F until β changes by less than ``tol``.  With several lags the lags are spread
    (Tiffany & Adams) and no iteration is needed."""
    kmax = float(tables.k_reduced[-1])
    if n_lags != 1:
        fit = fit_roger(tables, default_lags(n_lags, kmax), weights=weights)
        return fit, flutter_rfa(structure, fit, **sweep_kwargs)
    beta = k_start if k_start is not None else flutter_pk(structure, tables, **sweep_kwargs).k_reduced
    for _ in range(max_iter):
        fit = fit_roger(tables, [beta], weights=weights)
        fp = flutter_rfa(structure, fit, **sweep_kwargs)
        if abs(fp.k_reduced - beta) < tol * max(beta, 1e-6):
            break
        beta = fp.k_reduced
    return fit_roger(tables, [fp.k_reduced], weights=weights), fp
