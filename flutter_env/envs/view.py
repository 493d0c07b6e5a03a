"""What a law designed on an environment reads from it: one frozen object.

Every classical law binds through :func:`law_view` (``for_env(env)``), whatever it is handed —
a single environment, the batched twin (Gymnasium's or stable-baselines3's) or a core: the
sampled plant of any condition (padded to the environment's state size), its actuator and
limits, the observation map and the action scale.  No law reads the core itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from flutter_env.config import EnvConfig
from flutter_env.envs.dynamics import Actuator, Condition
from flutter_env.envs.observation import ObservationMap


@dataclass(frozen=True, eq=False)
class LawView:
    """The environment as a law sees it (module docstring).  ``model(mach)`` the aeroelastic
    model, ``condition(mach, q)`` the sampled plant + gust filter at (Mach, q̄ ratio or Pa)."""

    wing: Any
    config: EnvConfig
    dt: float
    obs_map: ObservationMap
    actuator: Actuator  # the nominal actuator
    command_scale: float  # rad of deflection an action of 1 asks for
    position_limit: float  # rad
    rate_limit: float  # rad/s
    n_plant: int  # plant states: 3n, (2 + L) n with L > 1 lags
    nz: int  # states of the sampled condition (plant, gust filter, padding)
    layout: tuple  # position of each plant state in the observation (None where absent)
    model: Callable[[float], Any]
    condition: Callable[..., Condition]

    @property
    def obs_dim(self) -> int:
        return self.obs_map.dim

    @property
    def observation(self) -> str:
        return self.obs_map.mode


def law_view(env) -> LawView:
    """The :class:`LawView` of an environment, its batched twin or its core."""
    core = getattr(getattr(env, "unwrapped", env), "core", env)
    if isinstance(core, LawView):
        return core
    return LawView(wing=core.wing, config=core.config, dt=core.dt, obs_map=core.obs_map, actuator=core.actuator,
                   command_scale=core.command_scale, position_limit=core.position_limit,
                   rate_limit=core.rate_limit, n_plant=core.n_plant, nz=core.nz,
                   layout=tuple(core.observation_layout()), model=core.model, condition=core.condition)
