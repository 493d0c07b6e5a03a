"""The environment's arguments as one frozen, validated object.

:class:`EnvConfig` is built once from the keyword arguments of ``gym.make`` (or of the
batched twins), validates every argument before any model is built, and is what the
simulation core, the evaluation runner and the training runs pass around and record.

Randomised conditions are explicit: ``Uniform(low, high)`` draws uniformly per episode,
``Choice(a, b, ...)`` picks one value per episode.  For literal-only front ends (rl-zoo's
``--env-kwargs``) a tuple ``(low, high)`` is read as ``Uniform`` and a list as ``Choice``;
JSON records always carry the explicit form (``{"uniform": [low, high]}``,
``{"choice": [...]}``), so a record read back is the distribution that was written.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from flutter_env._validate import (
    FlutterInputError,
    UnknownArgumentError,
    check_choice,
    check_count,
    check_finite,
    check_nonnegative,
    check_positive,
    check_range,
)
from flutter_env.analysis.gust import GUST_KINDS, VON_KARMAN_SCALE
from flutter_env.arguments import (  # the declared ranges and single-argument checks
    ACTUATOR_DRAWS,
    ACTUATORS,
    AUTHORITY_RANGE,
    DEFAULT_DT,
    DEFAULT_SENSORS,
    DIVERGENCE_TIP_RANGE,
    DT_MAX,
    DT_MIN,
    GUST_INTENSITY_MAX,
    GUST_SCALE_RANGE,
    IDEAL_TRAVEL_DEG,
    LAG_MAX,
    LIMITS,
    LOOP_DELAY_MAX,
    LOOP_GAIN_RANGE,
    MACH_MIN,
    MAX_EPISODE_STEPS,
    OBS_SCALES,
    OBSERVATIONS,
    POSITION_LIMIT_MAX_DEG,
    QBAR_MAX,
    QBAR_RATIO_MAX,
    RATE_LIMIT_MAX_DEG_S,
    REALISTIC_SENSOR_NOISE,
    RELEASE_TIP,
    REWARDS,
    SENSOR_NOISE_MAX,
    UNLIMITED_STEPS,
    check_flight_mach,
    check_limits,
    check_loop_delay,
    check_loop_delays,
    check_qbar_ratio,
    check_sensors,
)
from flutter_env.evaluation.distributions import (
    Choice,
    Distribution,
    Uniform,
    corners_of,
    describe,
    distribution,
    json_of,
    mean_of,
    nominal_of,
    sample_of,
)


def _with_fit(wing, rfa: Any):
    """``wing`` with its plant's rational fit ``rfa`` ('' the wing's own; 'roger-N')."""
    from flutter_env.wings import get_wing

    if not isinstance(rfa, str):
        raise FlutterInputError(f"rfa must be '' (the wing's own fit) or 'roger-N', got {rfa!r}")
    if not rfa:
        return wing
    if rfa.startswith("ms-"):
        raise FlutterInputError(f"rfa: the environment's plant needs a Roger fit ('roger-N'), got {rfa!r} "
                                "(a minimum-state fit gives the flutter analysis only)")
    if not hasattr(wing, "rfa"):
        raise FlutterInputError(f"rfa: wing {wing.name!r} has no choice of rational fit; leave rfa ''")
    return get_wing(wing, rfa=rfa)


@dataclass(frozen=True, eq=False)
class EnvConfig:
    """Every argument of ``FlutterSuppression-v0`` (the environment's docstring has the
    table), validated.  ``wing`` holds the wing object; ``limits`` is ``"auto"``,
    ``"scaled"``, ``"paper"`` or (deg, deg/s); ``initial_tip`` is resolved (0 with a gust, 5 mm without)."""

    wing: Any = "newsom"
    rfa: str = ""
    mach: Distribution = 0.9
    qbar_ratio: Distribution = 1.5
    qbar: float | None = None
    gust: str = "von_karman"
    gust_intensity: float = 1.0
    gust_scale: float = VON_KARMAN_SCALE
    dt: float = DEFAULT_DT
    actuator: str = "limited"
    limits: str | tuple[float, float] | None = None
    authority: Distribution = 1.0
    actuator_lag: Distribution = 0.0
    observation: str = "partial"
    obs_scale: str = "si"
    sensors: tuple[tuple[float, float], ...] | None = None
    sensor_noise: Distribution = 0.0
    loop_gain: Distribution = 1.0
    loop_delay: int | Choice = 0
    reward: str = "default"
    divergence_tip: float = 0.25
    divergence_penalty: float = 100.0
    initial_tip: float | None = None
    lqr_Q: np.ndarray | None = None
    lqr_R: float = 1.0
    max_steps: int = MAX_EPISODE_STEPS

    def __post_init__(self) -> None:
        from flutter_env.wings import WINGS, Wing, get_wing

        s = object.__setattr__
        if not isinstance(self.wing, (str, Wing)):
            raise FlutterInputError(f"wing must be a wing name ({', '.join(WINGS)}) or a Wing object, "
                                    f"got {self.wing!r}")
        s(self, "wing", get_wing(self.wing) if isinstance(self.wing, str) else self.wing)
        s(self, "wing", _with_fit(self.wing, self.rfa))
        s(self, "mach", distribution("mach", self.mach, check_flight_mach))
        if self.qbar is not None:
            s(self, "qbar", check_range("qbar", self.qbar, 0.0, QBAR_MAX, low_open=True, unit="Pa"))
        else:
            s(self, "qbar_ratio", distribution("qbar_ratio", self.qbar_ratio, check_qbar_ratio))
        s(self, "gust", check_choice("gust", self.gust, GUST_KINDS))
        s(self, "gust_intensity", check_nonnegative("gust_intensity", self.gust_intensity, "m/s"))
        if self.gust_intensity > GUST_INTENSITY_MAX:
            raise FlutterInputError(f"gust_intensity must lie in [0, {GUST_INTENSITY_MAX:g}] m/s, "
                                    f"got {self.gust_intensity:.6g}")
        s(self, "gust_scale", check_range("gust_scale", self.gust_scale, *GUST_SCALE_RANGE, unit="m"))
        s(self, "dt", check_range("dt", self.dt, DT_MIN, DT_MAX, unit="s"))
        s(self, "actuator", check_choice("actuator", self.actuator, ACTUATORS))
        s(self, "authority", distribution("authority", self.authority,
                                          lambda v: check_range("authority", v, *AUTHORITY_RANGE)))
        s(self, "actuator_lag", distribution("actuator_lag", self.actuator_lag,
                                             lambda v: check_range("actuator_lag", v, 0.0, LAG_MAX, unit="s")))
        s(self, "observation", check_choice("observation", self.observation, OBSERVATIONS))
        s(self, "obs_scale", check_choice("obs_scale", self.obs_scale, OBS_SCALES))
        s(self, "reward", check_choice("reward", self.reward, REWARDS))
        s(self, "divergence_tip", check_range("divergence_tip", self.divergence_tip, *DIVERGENCE_TIP_RANGE, unit="m"))
        s(self, "divergence_penalty", check_finite("divergence_penalty", self.divergence_penalty))
        if self.initial_tip is not None:
            s(self, "initial_tip", check_range("initial_tip", self.initial_tip, 0.0, self.divergence_tip, unit="m"))
        if not (isinstance(self.max_steps, int) and self.max_steps == UNLIMITED_STEPS):
            s(self, "max_steps", check_count("max_episode_steps", self.max_steps))
        s(self, "limits", check_limits(self.limits))
        if self.sensors is not None:
            s(self, "sensors", check_sensors(self.sensors))
        s(self, "sensor_noise", distribution("sensor_noise", self.sensor_noise,
                                             lambda v: check_range("sensor_noise", v, 0.0, SENSOR_NOISE_MAX,
                                                                   unit="m/s²")))
        s(self, "loop_gain", distribution("loop_gain", self.loop_gain,
                                          lambda v: check_range("loop_gain", v, *LOOP_GAIN_RANGE)))
        s(self, "loop_delay", check_loop_delays(self.loop_delay))
        if self.lqr_Q is not None:
            try:
                Q = np.asarray(self.lqr_Q, dtype=float)
            except (TypeError, ValueError):
                raise FlutterInputError(f"lqr_Q must be a square array of real numbers, got {self.lqr_Q!r}") from None
            if Q.ndim != 2 or Q.shape[0] != Q.shape[1] or not np.all(np.isfinite(Q)):
                raise FlutterInputError(f"lqr_Q must be a finite square matrix, got shape {Q.shape} "
                                        f"with {int(np.size(Q) - np.isfinite(Q).sum())} non-finite entries")
            s(self, "lqr_Q", Q)
        s(self, "lqr_R", check_positive("lqr_R", self.lqr_R))

    # -- resolved defaults -----------------------------------------------------------------
    @property
    def release_tip(self) -> float:
        """``initial_tip``, or its default: 0 with a gust (the gust excites the wing from the
        first step), a 5 mm release without one."""
        if self.initial_tip is not None:
            return self.initial_tip
        return RELEASE_TIP if (self.gust == "none" or self.gust_intensity == 0) else 0.0

    @property
    def limits_kind(self) -> str | tuple[float, float]:
        """``limits``, or its default: the ideal actuator is the paper's linear model, with a
        travel of ±90 deg that no linear law at the design point reaches (the paper's Q = 0
        full-state law needs 15.5 deg rms per m/s, beyond its own 12 deg); the limited one
        'auto' (the paper's limits on a wing of the paper's activity scale, else scaled:
        :func:`flutter_env.envs.dynamics.actuator_limits`)."""
        if self.limits is not None:
            return self.limits
        return (IDEAL_TRAVEL_DEG, RATE_LIMIT_MAX_DEG_S) if self.actuator == "ideal" else "auto"

    # -- the actuator and sensors, nominal and drawn ---------------------------------------
    @property
    def randomised_actuator(self) -> bool:
        """Whether any of :data:`ACTUATOR_DRAWS` is drawn per episode (domain randomisation)."""
        return any(not isinstance(getattr(self, n), float) for n in ACTUATOR_DRAWS)

    @property
    def randomised_loop(self) -> bool:
        """Whether the loop gain or delay is drawn per episode (robust training)."""
        return not isinstance(self.loop_gain, float) or isinstance(self.loop_delay, Choice)

    @property
    def nominal_loop(self) -> tuple[float, int]:
        """(gain, delay steps) the laws are designed for and a fixed batch runs at: the values, or
        1 and 0 where they are drawn (the perturbation is around the nominal loop)."""
        if self.randomised_loop:
            return 1.0, 0
        return float(self.loop_gain), int(self.loop_delay)

    def draw_loop(self, rng: np.random.Generator) -> tuple[float, int]:
        """(gain, delay steps) of one episode; draws in this order, only those that are drawn."""
        g = sample_of(self.loop_gain, rng)
        d = int(self.loop_delay.sample(rng)) if isinstance(self.loop_delay, Choice) else int(self.loop_delay)
        return g, d

    @property
    def nominal_authority(self) -> float:
        """The factor on both actuator limits the laws are designed for and the reward is
        scaled by: the value, or the mean of its distribution."""
        return mean_of(self.authority)

    @property
    def nominal_lag(self) -> float:
        """The actuator lag (s) the laws are designed for: the value, or its distribution's mean."""
        return mean_of(self.actuator_lag)

    @property
    def nominal_sensor_noise(self) -> float:
        """The accelerometers' noise (m/s² rms) the observers are designed for: the value, or
        its distribution's mean."""
        return mean_of(self.sensor_noise)

    @property
    def max_sensor_noise(self) -> float:
        return max(corners_of(self.sensor_noise))

    def draw_actuator(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """(authority, lag s, sensor noise m/s²) of one episode; draws in this order, only
        those that are randomised (a configuration without any draws nothing)."""
        return tuple(sample_of(getattr(self, n), rng) for n in ACTUATOR_DRAWS)

    @property
    def sensor_points(self) -> tuple[tuple[float, float], ...]:
        return DEFAULT_SENSORS if self.sensors is None else self.sensors

    # -- construction --------------------------------------------------------------------
    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "EnvConfig":
        """From the environment's keyword arguments; an unknown name is a ``TypeError`` in
        Python's own wording ("got an unexpected keyword argument 'NAME'") naming the valid ones."""
        names = cls.argument_names()
        bad = sorted(set(kwargs) - set(names))
        if bad:
            more = f" (and {', '.join(map(repr, bad[1:]))})" if len(bad) > 1 else ""
            raise UnknownArgumentError(f"FlutterEnv got an unexpected keyword argument {bad[0]!r}{more}: unknown "
                                       f"environment argument(s) {', '.join(bad)}; valid: {', '.join(names)}")
        return cls(**kwargs)

    @classmethod
    def argument_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if not f.name.startswith("_"))

    def replace(self, **changes: Any) -> "EnvConfig":
        """A copy with some arguments changed (validated again)."""
        kw = {n: getattr(self, n) for n in self.argument_names()}
        if "qbar_ratio" in changes and "qbar" not in changes:
            kw["qbar"] = None
        kw.update(changes)
        return EnvConfig.from_kwargs(**kw)

    # -- conditions ----------------------------------------------------------------------
    @property
    def nominal_mach(self) -> float:
        return nominal_of(self.mach)

    @property
    def q_absolute(self) -> bool:
        return self.qbar is not None

    def corner_conditions(self) -> list[tuple[float, float]]:
        """(Mach, q) at every corner of the randomisation (q: Pa or ratio, as configured)."""
        qs = (self.qbar,) if self.q_absolute else corners_of(self.qbar_ratio)
        return [(m, q) for m in corners_of(self.mach) for q in qs]

    def draw(self, rng: np.random.Generator, options: dict | None = None) -> tuple[float, float]:
        """(Mach, q) of one episode; draws in this order: Mach, then q̄ (only where randomised).
        ``options`` may fix ``mach`` and ``qbar_ratio`` for the episode."""
        opts = options or {}
        bad = sorted(set(opts) - {"mach", "qbar_ratio"})
        if bad:
            raise FlutterInputError(f"unknown reset option(s) {', '.join(bad)}; valid: mach, qbar_ratio")
        mach = self._option_mach(opts["mach"]) if "mach" in opts else sample_of(self.mach, rng)
        if "qbar_ratio" in opts:
            if self.q_absolute:
                raise FlutterInputError("options['qbar_ratio'] needs the environment built with qbar_ratio, not qbar")
            q = check_qbar_ratio(opts["qbar_ratio"])
        else:
            q = self.qbar if self.q_absolute else sample_of(self.qbar_ratio, rng)
        return mach, q

    def _option_mach(self, value: Any) -> float:
        """A Mach number fixed for one episode must be one this environment was sized for (the
        gust filter's order, and so the state size, depends on the airspeed)."""
        m = check_flight_mach(value)
        d = self.mach
        ok = (m == d) if isinstance(d, float) else (m in d.values if isinstance(d, Choice) else d.low <= m <= d.high)
        if not ok:
            raise FlutterInputError(f"options['mach'] = {m:g} lies outside this environment's Mach {describe(d)}; "
                                    f"build it with mach=Choice(...) or Uniform(...) covering {m:g}")
        return m

    # -- records -------------------------------------------------------------------------
    def to_json(self) -> dict:
        """JSON-able arguments (the wing by name; distributions in their explicit form)."""
        out = {}
        for n in self.argument_names():
            v = getattr(self, n)
            if n == "wing":
                v = v.name
            elif n == "lqr_Q" and v is not None:
                v = np.asarray(v).tolist()
            elif n == "sensors" and v is not None:
                v = [list(p) for p in v]
            elif n == "limits" and isinstance(v, tuple):
                v = list(v)
            out[n] = json_of(v)
        return out


def env_config(config: EnvConfig | None = None, **kwargs: Any) -> EnvConfig:
    """``config`` itself, or one built from keyword arguments (not both)."""
    if config is not None:
        if kwargs:
            raise FlutterInputError(f"pass either config or keyword arguments, not both (got {sorted(kwargs)})")
        return config
    return EnvConfig.from_kwargs(**kwargs)


def json_env_kwargs(kwargs: dict) -> dict:
    """Environment keyword arguments as JSON-able data, distributions in their explicit form
    (a tuple becomes ``{"uniform": ...}``, a list ``{"choice": ...}``): what a run records."""
    out = {}
    for k, v in kwargs.items():
        if k in ("mach", "qbar_ratio") + ACTUATOR_DRAWS:
            v = json_of(distribution(k, v, float)) if not isinstance(v, (int, float)) else v
        elif isinstance(v, tuple):
            v = list(v)
        elif hasattr(v, "name") and k == "wing":
            v = v.name
        out[k] = v
    return out


#: the public names (the distributions re-exported: ``from flutter_env.config import Uniform``)
__all__ = ["Choice", "Distribution", "EnvConfig", "Uniform", "env_config", "json_env_kwargs",
           # the declared ranges and checks of flutter_env.arguments, under their old address
           "ACTUATORS", "ACTUATOR_DRAWS", "AUTHORITY_RANGE", "DEFAULT_DT", "DEFAULT_SENSORS",
           "DIVERGENCE_TIP_RANGE", "DT_MAX", "DT_MIN", "GUST_INTENSITY_MAX", "GUST_SCALE_RANGE",
           "IDEAL_TRAVEL_DEG", "LAG_MAX", "LIMITS", "LOOP_DELAY_MAX", "LOOP_GAIN_RANGE", "MACH_MIN",
           "MAX_EPISODE_STEPS", "OBSERVATIONS", "OBS_SCALES", "POSITION_LIMIT_MAX_DEG", "QBAR_MAX",
           "QBAR_RATIO_MAX", "RATE_LIMIT_MAX_DEG_S", "REALISTIC_SENSOR_NOISE", "RELEASE_TIP", "REWARDS",
           "SENSOR_NOISE_MAX", "UNLIMITED_STEPS", "check_flight_mach", "check_limits", "check_loop_delay",
           "check_loop_delays", "check_qbar_ratio", "check_sensors"]
