"""The environment's declared ranges and the checks of its single arguments (the choices, the
limits of every number, the q̄ ratio, the flight Mach number, the actuator limits, the sensors and
the loop perturbation), before :class:`flutter_env.config.EnvConfig` puts them together."""

from __future__ import annotations

from typing import Any

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive, check_range
from flutter_env.evaluation.distributions import Choice, Uniform, distribution

OBSERVATIONS = ("full", "partial", "sensors")
OBS_SCALES = ("si", "unit")
ACTUATORS = ("ideal", "limited")
REWARDS = ("default", "lqr")
LIMITS = ("auto", "scaled", "paper")
DEFAULT_SENSORS = ((0.25, 1.0), (0.75, 1.0), (0.25, 0.6), (0.75, 0.6))  # (chord fraction, span fraction)
MAX_EPISODE_STEPS = 5000  # the registered time limit: 10 s at the default 2 ms step
DEFAULT_DT = 0.002  # s
RELEASE_TIP = 0.005  # m: initial tip deflection of a release when there is no gust
DIVERGENCE_TIP_RANGE = (1e-6, 100.0)  # m
POSITION_LIMIT_MAX_DEG = 90.0
QBAR_RATIO_MAX = 50.0  # beyond this the fitted aerodynamics are far outside their calibration
GUST_INTENSITY_MAX = 100.0  # m/s
SENSOR_NOISE_MAX = 1e3  # m/s², rms of the accelerometers' noise
AUTHORITY_RANGE = (0.05, 10.0)  # factor on both actuator limits (domain randomisation)
#: the actuator and sensor arguments that may be drawn per episode (domain randomisation)
ACTUATOR_DRAWS = ("authority", "actuator_lag", "sensor_noise")
#: a realistic accelerometer noise for the evaluation of observer-based laws: 0.05 m/s² rms
#: (about 5 milli-g over the 250 Hz sample band, a wind-tunnel-model MEMS or piezo sensor)
REALISTIC_SENSOR_NOISE = 0.05
GUST_SCALE_RANGE = (1.0, 1e5)  # m (MIL-F-8785C's 762 m in the middle)
DT_MAX = 0.1  # s (check_step then asks for the fastest root to be sampled 4 times a period)
DT_MIN = 1e-5  # s: 200 times the default rate; below it a second of flight is over 1e5 steps
QBAR_MAX = 1e6  # Pa: 14 times sea level's q̄ at Mach 1
#: max_steps of a core that never truncates (the time limit is then the caller's: gymnasium's
#: TimeLimit, the engine's duration)
UNLIMITED_STEPS = 2**62
LAG_MAX = 10.0  # s
LOOP_GAIN_RANGE = (0.01, 100.0)  # factor between the law's command and the actuator
LOOP_DELAY_MAX = 100  # steps of pure delay between the law's command and the actuator


def check_loop_delays(value) -> "int | Choice":
    """A loop delay, or a choice of them drawn per episode (robust training): integers of steps."""
    if isinstance(value, (dict, list, tuple, Choice, Uniform)):
        d = distribution("loop_delay", value, check_loop_delay)
        if not isinstance(d, Choice):
            raise FlutterInputError(f"loop_delay draws must be a choice of integers of steps ('0|1|2'), got {value!r}")
        return Choice(*[int(v) for v in d.values])
    return check_loop_delay(value)


def check_loop_delay(value) -> int:
    """A loop delay: an integer number of steps in [0, LOOP_DELAY_MAX]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= LOOP_DELAY_MAX:
        raise FlutterInputError(f"loop_delay must be an integer in [0, {LOOP_DELAY_MAX}] (steps), got {value!r}")
    return int(value)
RATE_LIMIT_MAX_DEG_S = 1e5
#: the ideal (linear) actuator's default travel, deg
IDEAL_TRAVEL_DEG = POSITION_LIMIT_MAX_DEG


def check_qbar_ratio(value: Any) -> float:
    """q̄ / open-loop flutter q̄: > 0 and at most 50 (beyond, the fitted aerodynamics are far
    outside their calibration)."""
    v = check_positive("qbar_ratio", value)
    if v > QBAR_RATIO_MAX:
        raise FlutterInputError(f"qbar_ratio must lie in (0, {QBAR_RATIO_MAX:g}], got {v:.6g}")
    return v


#: the slowest flight the environment flies (about 17 m/s in sea-level air)
MACH_MIN = 0.05


def check_flight_mach(mach: Any) -> float:
    """The environment flies the wing at Mach × its speed of sound: MACH_MIN <= M < 1."""
    return check_range("mach", mach, MACH_MIN, 1.0, high_open=True)


def check_limits(limits: Any) -> str | tuple[float, float] | None:
    """``limits``: None (the actuator's default), 'auto', 'scaled', 'paper' or (deg, deg/s)."""
    if limits is None:
        return None
    if isinstance(limits, (tuple, list)):
        if len(limits) != 2:
            raise FlutterInputError(f"limits must be 'auto', 'scaled', 'paper' or (deg, deg/s), got {limits!r}")
        return (check_range("position limit", limits[0], 0.0, POSITION_LIMIT_MAX_DEG, low_open=True, unit="deg"),
                check_range("rate limit", limits[1], 0.0, RATE_LIMIT_MAX_DEG_S, low_open=True, unit="deg/s"))
    if limits not in LIMITS:
        raise FlutterInputError(f"limits must be 'auto', 'scaled', 'paper' or (deg, deg/s), got {limits!r}")
    return limits


def check_sensors(points: Any) -> tuple[tuple[float, float], ...]:
    """Accelerometer points (chord fraction, span fraction), each in [0, 1]: at least one."""
    try:
        pts = [tuple(p) for p in points]
    except TypeError:
        raise FlutterInputError(f"sensors must be a list of (chord fraction, span fraction), got {points!r}") from None
    if not pts:
        raise FlutterInputError("sensors must hold at least one (chord fraction, span fraction) point, got none")
    out = []
    for i, p in enumerate(pts):
        if len(p) != 2:
            raise FlutterInputError(f"sensors[{i}] must be (chord fraction, span fraction), got {p!r}")
        out.append((check_range(f"sensors[{i}] chord fraction", p[0], 0.0, 1.0),
                    check_range(f"sensors[{i}] span fraction", p[1], 0.0, 1.0)))
    return tuple(out)
