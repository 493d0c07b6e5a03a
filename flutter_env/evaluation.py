"""The one episode runner and the evaluation protocol every evaluator shares.

:func:`run_episodes` runs any policy with stable-baselines3's ``predict`` on the batched
twin: ``episodes`` copies side by side, episode i seeded ``seed + i`` (common random
numbers across controllers), and returns survival and per-unit-gust rms δ and δ̇ over the
surviving episodes.  :func:`survival_boundary` bisects the q̄ ratio at which the survival
rate's Wilson 95 % lower bound falls below the protocol's level: one boundary method for
every law.  :class:`EvaluationProtocol` names the numbers these take — design margin,
episode counts and lengths, seed offsets, search ceilings, allowables — once, so that the
CLI, the suite and training evaluate alike and ``results.json`` records them.

A policy is any object with ``predict(obs, state, episode_start, deterministic)``; one that
also has ``for_env(env)`` is bound to the environment it runs in first (a linear law reads the
environment's observation layout and action scale that way).  Recurrent or observer
policies carry their state through ``predict``'s ``state`` slot, reset by ``episode_start``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np

from flutter_env import published
from flutter_env._validate import FlutterInputError
from flutter_env.config import DEFAULT_DT


@dataclass(frozen=True)
class EvaluationProtocol:
    """How a law is judged (every field recorded in ``results.json`` → ``protocol``).

    - ``design_margin``: linear laws are designed at this × the open-loop flutter q̄ of each
      Mach number and keep their gains (the paper's 1.5).
    - ``episodes`` × ``duration_s``: time-domain episodes of an evaluation (CLI ``evaluate``);
      the suite's grid and training's periodic evaluation set their own counts.
    - ``training_eval_seed``: first seed of training's periodic evaluation (held apart from
      the suite's seeds, which start at the grid's seed).
    - ``boundary_episodes`` × ``boundary_duration_s``, ``boundary_seed_offset`` (added to the
      evaluation seed), ``boundary_tolerance``: the empirical boundary's bisection.
    - ``learned_ceiling``: top of the empirical boundary search (q̄ ratio), for every law;
      ``linear_ceiling``: top of the small-signal (analytic) search (q̄ ratio).
    - ``boundary_level``: the survival boundary is the largest q̄ ratio at which the Wilson
      95 % lower bound of the survival rate over the boundary episodes is at least this
      (:func:`survival_boundary`); the same for every law.
    - allowables: the paper's rms δ, δ̇ per m/s of gust; a wing's paper-equivalent
      allowables are these × its activity scale.
    """

    design_margin: float = published.DESIGN_MARGIN
    episodes: int = 10
    duration_s: float = 10.0
    training_eval_episodes: int = 16
    training_eval_duration_s: float = 20.0
    training_eval_seed: int = 10_000
    boundary_episodes: int = 16
    boundary_duration_s: float = 10.0
    boundary_level: float = 0.5
    boundary_seed_offset: int = 50_000
    boundary_tolerance: float = 0.02
    learned_ceiling: float = 3.0
    linear_ceiling: float = 5.0
    history_duration_s: float = 10.0
    allowable_rms_delta_deg_per_mps: float = published.ALLOWABLE_RMS_DELTA_DEG
    allowable_rms_rate_deg_s_per_mps: float = published.ALLOWABLE_RMS_RATE_DEG_S

    def to_json(self) -> dict:
        return asdict(self)


PROTOCOL = EvaluationProtocol()


def bind_policy(policy: Any, env: Any) -> Any:
    """``policy.for_env(env)`` where the policy has it (linear laws), else the policy itself."""
    return policy.for_env(env) if hasattr(policy, "for_env") else policy


def ci95(per: np.ndarray) -> list[float]:
    """Normal-approximation 95 % interval of the mean of per-episode values."""
    if per.size == 0:
        return [math.nan, math.nan]
    m = float(per.mean())
    h = 1.96 * float(per.std(ddof=1)) / math.sqrt(per.size) if per.size > 1 else math.nan
    return [m - h, m + h]


def run_episodes(policy: Any, env_kwargs: dict, episodes: int = 10, duration: float = 10.0, seed: int = 0,
                 record: int = 0) -> dict:
    """Time-domain metrics of a policy over ``episodes`` episodes of ``duration`` seconds run
    side by side in the batched twin (module docstring).  Per-episode rms δ and δ̇ (deg,
    deg/s per m/s of gust intensity) are taken over surviving episodes; ``record`` > 0 keeps
    the first episode's δ, tip deflection and gust histories (that many steps) for plots."""
    from flutter_env.envs.sb3 import FlutterVecEnv

    n = int(episodes)
    if n < 1:
        raise FlutterInputError(f"episodes must be >= 1, got {episodes}")
    kw = dict(env_kwargs)
    dt = float(kw.get("dt", DEFAULT_DT))
    steps = int(round(float(duration) / dt))
    if steps < 1:
        raise FlutterInputError(f"duration must be at least one step ({dt} s), got {duration}")
    venv = FlutterVecEnv(n, seed=int(seed), max_episode_steps=steps + 1, **kw)
    obs = venv.reset()
    pol = bind_policy(policy, venv)
    core = venv.core
    sigma = core.sigma if core.sigma > 0 else 1.0
    alive = np.ones(n, dtype=bool)
    sq = np.zeros((2, n))
    peak = np.zeros((2, n))
    at_limit = np.zeros(n)
    returns = np.zeros(n)
    counted = np.zeros(n)
    hist = []
    state = None
    starts = np.ones(n, dtype=bool)
    for k in range(steps):
        action, state = pol.predict(obs, state=state, episode_start=starts, deterministic=True)
        obs, rew, done, infos = venv.step(np.asarray(action, dtype=np.float32).reshape(n, 1))
        starts = done
        d, r = core.delta, core.delta_rate
        returns += np.where(alive, rew, 0.0)
        term = done & alive
        live = alive & ~term
        sq += np.where(live, np.stack([d, r]) ** 2, 0.0)
        peak = np.maximum(peak, np.where(live, np.abs(np.stack([d, r])), 0.0))
        at_limit += np.where(live, core.actuator.at_limit(d, r), 0.0)
        counted += live
        if record and k < record and alive[0]:  # the first episode only, up to its end
            hist.append((float(d[0]), core.tip_deflection(0), core.gust_at(0)))
        alive &= ~term
    surv = alive
    per = np.sqrt(sq[:, surv] / np.maximum(counted[surv], 1)) * (180 / math.pi) / sigma
    out = {"episodes": n, "duration_s": steps * dt, "seed": int(seed), "survival_rate": float(surv.mean()),
           "gust": core.gust, "gust_intensity_m_s": core.sigma, "actuator": core.actuator.kind,
           "position_limit_deg": math.degrees(core.position_limit), "rate_limit_deg_s": math.degrees(core.rate_limit),
           "td_rms_delta_deg_per_mps": float(np.sqrt(np.mean(per[0] ** 2))) if surv.any() else None,
           "td_rms_delta_rate_deg_s_per_mps": float(np.sqrt(np.mean(per[1] ** 2))) if surv.any() else None,
           "td_rms_delta_deg_per_mps_ci95": ci95(per[0]),
           "td_rms_delta_rate_deg_s_per_mps_ci95": ci95(per[1]),
           "peak_delta_deg": float(np.degrees(peak[0].max())),
           "peak_delta_rate_deg_s": float(np.degrees(peak[1].max())),
           "limit_fraction": float(at_limit.sum() / max(counted.sum(), 1)),
           "mean_return": float(returns.mean())}
    if record:
        out["history"] = {"dt": dt, "delta_rad": [h[0] for h in hist], "tip_m": [h[1] for h in hist],
                          "w_g_m_s": [h[2] for h in hist]}
    return out


def bisect_boundary(ok: Callable[[float], bool], lo: float, hi: float, tol: float, what: str) -> dict:
    """Largest q̄ ratio in [lo, hi] at which ``ok(ratio)`` holds (it holds below, fails above),
    by bisection to ``tol``; ``found`` False where it fails at ``lo`` or holds at ``hi``."""
    if not ok(lo):
        return {"qbar_ratio": None, "found": False, "note": f"{what} fails at the lower end {lo:g}"}
    if ok(hi):
        return {"qbar_ratio": hi, "found": False, "note": f"{what} holds up to the search ceiling {hi:g}"}
    a, b = lo, hi
    while b - a > tol:
        m = 0.5 * (a + b)
        a, b = (m, b) if ok(m) else (a, m)
    return {"qbar_ratio": 0.5 * (a + b), "found": True}


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (``scipy.stats.binomtest``; 95 %)."""
    from scipy.stats import binomtest

    if n <= 0:
        return (0.0, 1.0)
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def survival_boundary(policy: Any, env_kwargs: dict, episodes: int = PROTOCOL.boundary_episodes,
                      duration: float = PROTOCOL.boundary_duration_s, seed: int = PROTOCOL.boundary_seed_offset,
                      lo: float = 0.5, hi: float = PROTOCOL.learned_ceiling, tol: float = PROTOCOL.boundary_tolerance,
                      level: float = PROTOCOL.boundary_level) -> dict:
    """The survival boundary, one method for every law: the largest q̄ ratio in [lo, hi] at
    which the Wilson 95 % lower bound of the survival rate over ``episodes`` episodes of
    ``duration`` s (common gust records, seeds from ``seed``) is at least ``level``, by
    bisection to ``tol``.  Returns the ratio, the bracket [last passing, first failing] and
    the survival and its interval at both ends."""
    probes: dict[float, tuple[int, int]] = {}

    def ok(r: float) -> bool:
        res = run_episodes(policy, {**env_kwargs, "qbar_ratio": r}, episodes, duration, seed)
        k = int(round(res["survival_rate"] * episodes))
        probes[r] = (k, episodes)
        return wilson_interval(k, episodes)[0] >= level

    out = bisect_boundary(ok, lo, hi, tol, f"survival (lower 95 % bound ≥ {level:g})")
    passing = [r for r in probes if wilson_interval(*probes[r])[0] >= level]
    failing = [r for r in probes if wilson_interval(*probes[r])[0] < level]
    a = max(passing) if passing else None
    b = min(failing) if failing else None

    def at(r):
        if r is None:
            return None
        k, n = probes[r]
        return {"qbar_ratio": r, "survival_rate": k / n, "survival_ci95": list(wilson_interval(k, n))}

    return {**out, "bracket": [a, b], "passing": at(a), "failing": at(b), "episodes": episodes,
            "duration_s": duration, "level": level}
