"""One pass from a validated configuration to the parts of a running core.

    config → models at every Mach number the episodes may meet (shared per process)
           → observation map (and its reference scale)
           → actuator (rated limits), reward, the corner conditions' sampled matrices
           → state size nz (the largest corner's [X, x_f]) and noise directions nr
             (the largest numerical rank of a corner's exact discrete noise factor L)

Each step reads the configuration and what the steps before it returned, never a part's
attributes a second time; :class:`CoreParts` is what :class:`flutter_env.envs.core.FlutterCore`
is built from.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic.published import DESIGN_MARGIN
from flutter_env.analysis.discrete import factor_rank
from flutter_env.config import EnvConfig
from flutter_env.envs.dynamics import Actuator, Reward, actuator_limits, make_reward, sample_condition
from flutter_env.envs.observation import ObservationMap, observation_map, observation_scale


@functools.lru_cache(maxsize=32)
def shared_model(wing, mach: float):
    """``wing.model(mach)``, one per process for a (hashable, frozen) wing, with its flutter
    point (kept on the model), computed once however many cores are built (the evaluation engine
    builds one per batch) and on one BLAS thread, so that a result does not depend on which
    caller, threaded or not, built the shared model first."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        model = wing.model(mach)
        model.flutter()
    return model


@dataclass(frozen=True, eq=False)
class CoreParts:
    """The parts of a core (module docstring): ``models`` by Mach number (the nominal's and
    every corner's), the observation map, the nominal actuator and its rated limits
    ``rated_limits`` (rad, rad/s), the wing's activity scale where the limits used it (else
    None), the reward, the wing's tip-deflection row, the modal and plant state sizes, and the
    sampled state size ``nz`` and noise directions ``nr`` every condition is padded to."""

    config: EnvConfig
    models: dict[float, Any]
    obs_map: ObservationMap
    actuator: Actuator
    rated_limits: tuple[float, float]
    activity_scale: Any
    reward_fn: Reward
    tip_row: np.ndarray
    n_modes: int
    n_plant: int
    nz: int
    nr: int

    @property
    def nominal(self):
        """The aeroelastic model at the configuration's nominal Mach number."""
        return self.models[self.config.nominal_mach]


def build_parts(cfg: EnvConfig) -> CoreParts:
    """The :class:`CoreParts` of a validated configuration, in the module docstring's order."""
    wing, corners, mach0 = cfg.wing, cfg.corner_conditions(), cfg.nominal_mach
    au, lag = cfg.nominal_authority, cfg.nominal_lag
    mo = wing.modal_outputs() if hasattr(wing, "modal_outputs") else {}
    if "tip_deflection" not in mo:
        raise FlutterInputError(f"wing {wing.name!r} defines no tip deflection; the environment needs one")
    tip_row = np.asarray(mo["tip_deflection"], dtype=float)
    models = {m: shared_model(wing, m) for m in dict.fromkeys([mach0, *(m for m, _ in corners)])}
    nominal = models[mach0]
    n_modes, n_lags = nominal.structure.n, nominal.fit.n_lags
    n_plant = (2 + n_lags) * n_modes
    obs_map = observation_map(cfg, wing, n_modes, n_lags)
    if cfg.obs_scale == "unit":
        obs_map = dataclasses.replace(obs_map, scale=observation_scale(obs_map, wing, nominal, DESIGN_MARGIN))
    pos, rate, scale = actuator_limits(cfg, nominal)
    actuator = Actuator(cfg.actuator, pos * au, rate * au, lag, cfg.dt, command_scale=pos)
    reward_fn = make_reward(cfg, actuator, n_plant)
    # every condition the copies may meet validated (dt against the fastest root), unpadded
    sampled = [sample_condition(models[m], cfg, m, q, 0) for m, q in corners]
    nz = max(c.Phi.shape[0] for c in sampled)
    # noise directions: the exact Q_d has numerical rank ≈ 6 (of 25 states) in double precision
    nr = max(factor_rank(c.L) for c in sampled)
    return CoreParts(config=cfg, models=models, obs_map=obs_map, actuator=actuator, rated_limits=(pos, rate),
                     activity_scale=scale, reward_fn=reward_fn, tip_row=tip_row, n_modes=n_modes, n_plant=n_plant,
                     nz=nz, nr=nr)


__all__ = ["CoreParts", "build_parts", "shared_model"]
