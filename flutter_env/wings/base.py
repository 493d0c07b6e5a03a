"""What every wing provides to the pipeline, and the frozen-parameter mechanics behind
``--set NAME=VALUE`` overrides."""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod

import numpy as np

from flutter_env._validate import FlutterInputError, check_mach
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.flutter import flutter_pk
from flutter_env.aeroelastic.minimum_state import fit_minimum_state, flutter_weights
from flutter_env.aeroelastic.model import AeroelasticModel, fit_at_flutter
from flutter_env.aeroelastic.rfa import fit_roger, optimal_lags, parse_rfa
from flutter_env.aeroelastic.statespace import StructuralModel
from flutter_env.records.cache import cached_array, key_of


class Wing(ABC):
    """A wing: structure, aerodynamic tables per Mach number, and how its flutter is swept.

    Subclasses are frozen dataclasses whose fields are the wing's parameters."""

    machs = (0.0,)
    default_aero = "dlm"
    aero_methods = ("dlm", "strip")
    n_lags = 1

    @abstractmethod
    def structure(self) -> StructuralModel: ...

    @abstractmethod
    def tables(self, mach: float, aero: str | None = None) -> AeroTables: ...

    @abstractmethod
    def sweep_at(self, mach: float) -> dict:
        """{'velocity': U} for a match-point (density) sweep, {'density': rho} for an
        airspeed sweep."""

    def parameters(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    def with_overrides(self, **overrides) -> "Wing":
        """A copy with parameters replaced; unknown names and bad values raise."""
        names = {f.name: f for f in dataclasses.fields(self)}  # type: ignore[arg-type]
        clean = {}
        for key, value in overrides.items():
            if key == "name":
                valid = ", ".join(sorted(set(names) - {"name"}))
                raise FlutterInputError(f"a wing's name cannot be overridden (got name={value!r}); "
                                        f"valid parameters of {self.name!r}: {valid}")
            if key not in names:
                raise FlutterInputError(
                    f"unknown parameter {key!r} for wing {self.name!r}; valid: {', '.join(sorted(names))}")
            current = getattr(self, key)
            try:
                if isinstance(current, bool):
                    clean[key] = str(value).lower() in ("1", "true", "yes") if isinstance(value, str) else bool(value)
                elif isinstance(current, int):
                    clean[key] = int(value)
                elif isinstance(current, float):
                    clean[key] = float(value)
                elif isinstance(current, tuple):
                    seq = value.split(",") if isinstance(value, str) else value
                    clean[key] = tuple(float(v) for v in seq)
                else:
                    clean[key] = value
            except (TypeError, ValueError):
                kind = type(current).__name__ if not isinstance(current, tuple) else "comma-separated numbers"
                raise FlutterInputError(f"wing parameter {key} must be {kind}, got {value!r}") from None
        try:
            return dataclasses.replace(self, **clean)  # type: ignore[type-var]
        except FlutterInputError:
            raise
        except (TypeError, ValueError, ZeroDivisionError, OverflowError) as exc:
            raise FlutterInputError(f"wing {self.name!r} with {overrides}: {exc}") from None

    def modal_outputs(self) -> dict[str, np.ndarray]:
        """Physical outputs linear in the modal coordinates, name → row r with value r·q
        (SI units); their rates and accelerations follow from q̇, q̈."""
        return {}

    def flutter_indices(self, point) -> dict:
        """Non-dimensional figures of a flutter point that this kind of wing is judged by
        (none by default; the typical section's speed index and frequency ratio)."""
        return {}

    def fit_weights(self, k: np.ndarray) -> np.ndarray | None:
        """Least-squares weights of the tabulated k in the Roger fit (None: uniform)."""
        return None

    #: 0: each Mach number's fit takes its own β = k_F; a Mach number of the wing's table:
    #: every Mach number's fit takes the β found at that one (one lag root for the study)
    lag_mach: float = 0.0

    def fit(self, st: StructuralModel, tb: AeroTables, sw: dict):
        """The Roger fit this wing uses (its lags and row weights; β = k_F, cached); a wing
        whose ``rfa`` is 'roger-N' with N > 1 takes N lag roots optimised on each Mach
        number's tables (:func:`flutter_env.aeroelastic.rfa.optimal_lags`, cached), 'roger-1' one lag,
        'ms-M' Karpel's minimum-state fit (:mod:`flutter_env.aeroelastic.minimum_state`, its roots cached).

        With ``lag_mach`` set and another Mach number asked for, the lag roots are those of
        the fit at ``lag_mach`` (β = k_F there) and only the coefficient matrices are refitted."""
        weights = self.fit_weights(tb.k_reduced)
        kind, n = parse_rfa(getattr(self, "rfa", "") or None) or ("roger", None)
        if kind == "ms":  # 'ms-M': Karpel's form, weighted towards the tables' p-k flutter frequency
            w = flutter_weights(tb.k_reduced, flutter_pk(st, tb, **sw).k_reduced)
            key = key_of("minimum-state-v1", tb.Q_hh, tb.Q_hd, tb.Q_hg, tb.k_reduced, tb.b_ref, tb.mach, n, w)
            betas = cached_array("betas", key,
                                 lambda: fit_minimum_state(tb, n, weights=w, search_evaluations=600).betas)
            return fit_minimum_state(tb, n, betas=betas, weights=w)
        if n is not None and n > 1:  # 'roger-N': N lag roots optimised on this Mach number's tables
            key = key_of("roger-optimal-v1", tb.Q_hh, tb.Q_hd, tb.Q_hg, tb.k_reduced, tb.b_ref, tb.mach, n, weights)
            return fit_roger(tb, cached_array("betas", key, lambda: optimal_lags(tb, n, weights)), weights=weights)
        n_lags = self.n_lags if n is None else 1
        ref = float(self.lag_mach or 0.0)
        if ref > 0.0 and abs(ref - float(tb.mach)) > 1e-12:
            tr = self.tables(ref, tb.method)
            betas = _fit_cached(st, tr, self.sweep_at(ref), n_lags, self.fit_weights(tr.k_reduced)).betas
            return fit_roger(tb, betas, weights=weights)
        return _fit_cached(st, tb, sw, n_lags, weights)

    def check_aero(self, aero: str | None) -> str:
        aero = aero or self.default_aero
        if aero not in self.aero_methods:
            raise FlutterInputError(f"aero must be one of {self.aero_methods} for wing {self.name!r}, got {aero!r}")
        return aero

    def model(self, mach: float | None = None, aero: str | None = None) -> AeroelasticModel:
        """The assembled model: structure, tables, Roger fit with β = k_F."""
        mach = self.machs[-1] if mach is None else check_mach(mach)
        aero = self.check_aero(aero)
        st = self.structure()
        tb = self.tables(mach, aero)
        sw = self.sweep_at(mach)
        fit = self.fit(st, tb, sw)
        sweep = "density" if "velocity" in sw else "velocity"
        return AeroelasticModel(wing=self.name, mach=mach, structure=st, tables=tb, fit=fit,
                                velocity=sw.get("velocity"), density=sw.get("density"), sweep=sweep)


def _fit_cached(st: StructuralModel, tb: AeroTables, sw: dict, n_lags: int, weights: np.ndarray | None):
    """The β iteration is the costly part of a warm build: its result (the lag roots) is
    cached on disk under a key of every input."""

    key = key_of("roger-betas-v1", st.M, st.K, tb.Q_hh, tb.Q_hd, tb.Q_hg, tb.k_reduced, tb.b_ref, tb.mach,
                 sorted(sw.items()), n_lags, weights)
    betas = cached_array("betas", key, lambda: fit_at_flutter(st, tb, sw, n_lags=n_lags, weights=weights)[0].betas)
    return fit_roger(tb, betas, weights=weights)


def k_table(values: tuple[float, ...]) -> np.ndarray:
    return np.asarray(sorted(set(float(v) for v in values)), dtype=float)
