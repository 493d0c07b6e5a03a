"""The engine's records: a test condition (``Cell``), one cell's per-episode outcomes
(``Episodes``: failure code, steps, rms δ and δ̇ per m/s, peaks, time at a limit, return) and
their summary (``CellResult``: :data:`CELL_COLUMNS`, one name per quantity)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from flutter_env._validate import check_count, check_nonnegative, check_positive, check_range
from flutter_env.config import LOOP_GAIN_RANGE, check_flight_mach, check_loop_delay, check_qbar_ratio

FAIL_NONE = 0


FAIL_DIVERGED = 1


FAIL_ACTION = 2


FAILURES = {FAIL_NONE: "survived", FAIL_DIVERGED: "diverged", FAIL_ACTION: "action not finite"}


@dataclass(frozen=True)
class Cell:
    """One test condition of a batch: q̄ / q̄_F, σ_w (m/s), and the actuator and sensors
    (None: the batch's nominal); its Mach number (None: the batch's)."""

    qbar_ratio: float
    gust_intensity: float = 1.0
    authority: float | None = None
    actuator_lag: float | None = None
    sensor_noise: float | None = None
    loop_gain: float | None = None  # a known loop perturbation (None: the batch's; the core's loop_gain)
    loop_delay: int | None = None  # steps (None: the batch's)
    duration_s: float | None = None  # None: the batch's episode length
    seed: int | None = None  # the seed of its first episode; None: the batch's
    episodes: int | None = None  # None: the batch's count
    mach: float | None = None  # None: the batch's Mach number

    def __post_init__(self) -> None:
        object.__setattr__(self, "qbar_ratio", check_qbar_ratio(self.qbar_ratio))
        if self.mach is not None:
            object.__setattr__(self, "mach", check_flight_mach(self.mach))
        s = check_nonnegative("gust_intensity", self.gust_intensity, "m/s")
        object.__setattr__(self, "gust_intensity", s)
        if self.duration_s is not None:
            object.__setattr__(self, "duration_s", check_positive("duration_s", self.duration_s, "s"))
        if self.episodes is not None:
            check_count("episodes", self.episodes)
        if self.loop_gain is not None:
            object.__setattr__(self, "loop_gain", check_range("loop_gain", self.loop_gain, *LOOP_GAIN_RANGE))
        if self.loop_delay is not None:
            object.__setattr__(self, "loop_delay", check_loop_delay(self.loop_delay))

    @property
    def custom_actuator(self) -> bool:
        return any(v is not None for v in (self.authority, self.actuator_lag, self.sensor_noise))

    @property
    def custom_loop(self) -> bool:
        return self.loop_gain is not None or self.loop_delay is not None


@dataclass(frozen=True, eq=False)
class Episodes:
    """Per-episode outcomes of one cell (module docstring); arrays over the episodes."""

    cell: Cell
    seed: int
    dt: float
    n_steps: int
    failure: np.ndarray  # FAIL_* codes
    steps: np.ndarray
    rms_delta_deg_per_mps: np.ndarray
    rms_delta_rate_deg_s_per_mps: np.ndarray
    peak_delta_deg: np.ndarray
    peak_delta_rate_deg_s: np.ndarray
    limit_steps: np.ndarray
    returns: np.ndarray

    @property
    def survived(self) -> np.ndarray:
        return self.failure == FAIL_NONE

    @property
    def env_steps(self) -> int:
        """The env steps the episodes took: each its steps, a failing episode one more (its
        failing step)."""
        return int(self.steps.sum()) + int((~self.survived).sum())

    @property
    def time_s(self) -> np.ndarray:
        """Time to failure (s: the end of the step that failed), or the episode length where it
        survived (censored)."""
        return np.where(self.survived, self.steps, self.steps + 1) * self.dt

    @property
    def duration_s(self) -> float:
        return self.n_steps * self.dt

    def to_json(self) -> dict:
        """Per-episode data (seeds ``seed`` .. ``seed + n - 1``; rms only where survived)."""
        s = self.survived
        return {"seed": self.seed, "duration_s": self.duration_s, "survived": s.astype(int).tolist(),
                "failure_time_s": [None if ok else round(float(t), 6) for ok, t in zip(s, self.time_s)],
                "rms_delta_deg_per_mps": [float(v) if ok else None for ok, v in zip(s, self.rms_delta_deg_per_mps)],
                "rms_delta_rate_deg_s_per_mps": [float(v) if ok else None
                                                 for ok, v in zip(s, self.rms_delta_rate_deg_s_per_mps)],
                "failures": {FAILURES[c]: int(np.sum(self.failure == c)) for c in (FAIL_DIVERGED, FAIL_ACTION)}}


#: the time-domain metrics of a cell: one name per quantity (``results.json`` → columns)
CELL_COLUMNS = {
    "episodes": "episodes run (seeds seed .. seed + episodes - 1)",
    "duration_s": "episode length (s)",
    "survival_rate": "fraction of episodes without divergence (a non-finite action counts as a failure)",
    "failures_action_not_finite": "episodes ended by a non-finite action of the law (failures, counted above)",
    "td_rms_delta_deg_per_mps": "time-domain rms δ per unit gust over surviving episodes (deg per m/s)",
    "td_rms_delta_ci_low": "normal 95 % interval over the surviving episodes of the above, low",
    "td_rms_delta_ci_high": "the same, high",
    "td_rms_delta_rate_deg_s_per_mps": "time-domain rms δ̇ per unit gust over surviving episodes (deg/s per m/s)",
    "td_rms_delta_rate_ci_low": "normal 95 % interval of the above, low",
    "td_rms_delta_rate_ci_high": "the same, high",
    "peak_delta_deg": "largest |δ| (deg)",
    "peak_delta_rate_deg_s": "largest |δ̇| (deg/s)",
    "limit_fraction": "fraction of steps at the position or rate limit",
    "mean_return": "mean episode return (the environment's reward)",
}


@dataclass(frozen=True)
class CellResult:
    """A cell's summary (:data:`CELL_COLUMNS`); None where no episode survived."""

    episodes: int
    duration_s: float
    survival_rate: float
    failures_action_not_finite: int
    td_rms_delta_deg_per_mps: float | None
    td_rms_delta_ci_low: float | None
    td_rms_delta_ci_high: float | None
    td_rms_delta_rate_deg_s_per_mps: float | None
    td_rms_delta_rate_ci_low: float | None
    td_rms_delta_rate_ci_high: float | None
    peak_delta_deg: float
    peak_delta_rate_deg_s: float
    limit_fraction: float
    mean_return: float

    def to_json(self) -> dict:
        return asdict(self)


assert tuple(f.name for f in fields(CellResult)) == tuple(CELL_COLUMNS)


def _ci95(per: np.ndarray) -> tuple[float | None, float | None]:
    if per.size < 2:
        return (None, None)
    m = float(per.mean())
    h = 1.96 * float(per.std(ddof=1)) / math.sqrt(per.size)
    return (m - h, m + h)


def summarise(ep: Episodes) -> CellResult:
    """The cell summary of :class:`Episodes` (module docstring)."""
    s = ep.survived
    d, r = ep.rms_delta_deg_per_mps[s], ep.rms_delta_rate_deg_s_per_mps[s]
    any_s = bool(s.any())
    dl, dh = _ci95(d)
    rl, rh = _ci95(r)
    counted = float(np.maximum(ep.steps, 0).sum())
    return CellResult(
        episodes=int(s.size), duration_s=ep.duration_s, survival_rate=float(s.mean()),
        failures_action_not_finite=int(np.sum(ep.failure == FAIL_ACTION)),
        td_rms_delta_deg_per_mps=float(np.sqrt(np.mean(d**2))) if any_s else None,
        td_rms_delta_ci_low=dl, td_rms_delta_ci_high=dh,
        td_rms_delta_rate_deg_s_per_mps=float(np.sqrt(np.mean(r**2))) if any_s else None,
        td_rms_delta_rate_ci_low=rl, td_rms_delta_rate_ci_high=rh,
        peak_delta_deg=float(ep.peak_delta_deg.max()), peak_delta_rate_deg_s=float(ep.peak_delta_rate_deg_s.max()),
        limit_fraction=float(ep.limit_steps.sum() / max(counted, 1.0)), mean_return=float(ep.returns.mean()))
