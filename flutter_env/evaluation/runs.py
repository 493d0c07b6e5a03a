"""The episode runs and survival curve every evaluator shares (the protocol's numbers:
:mod:`flutter_env.evaluation.protocol`, re-exported here).

Every time-domain number goes through the engine (:func:`flutter_env.evaluation.engine.run_batch`):
:func:`run_episodes` is one cell of it (training's periodic evaluation, quick checks), and
:func:`survival_curve` runs a law over a ladder of q̄ ratios in one batch and reads the
survival boundary from the curve.

A policy is any object with ``predict(obs, state, episode_start, deterministic)``; one that
also has ``for_env(env)`` is bound to the environment it runs in first (a linear law reads the
environment's observation layout and action scale that way; an observer is designed on it).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.evaluation.engine import bind_policy, run_batch
from flutter_env.evaluation.episodes import Cell, summarise
from flutter_env.evaluation.protocol import DESIGN_CONDITION, PROTOCOL, EvaluationProtocol, detectable_difference

__all__ = ["DESIGN_CONDITION", "PROTOCOL", "EvaluationProtocol",
           "bind_policy", "detectable_difference", "ladder_cells", "read_boundary", "refine_ratios",
           "run_episodes", "survival_curve", "wilson_interval", "bisect_boundary"]


def _config(env_kwargs: dict | EnvConfig) -> EnvConfig:
    if isinstance(env_kwargs, EnvConfig):
        return env_kwargs
    kw = dict(env_kwargs)
    kw.pop("max_episode_steps", None)
    return EnvConfig.from_kwargs(**kw)


def run_episodes(policy: Any, env_kwargs: dict, episodes: int = 10, duration: float = 10.0, seed: int = 0,
                 record: int = 0) -> dict:
    """Time-domain metrics (:data:`flutter_env.evaluation.episodes.CELL_COLUMNS`) of a policy over
    ``episodes`` episodes of ``duration`` s at the condition of ``env_kwargs`` (episode e
    seeded ``seed + e``), one cell of the engine; ``record`` > 0 keeps the first episode's δ,
    tip deflection and gust histories (up to that many steps) for plots."""
    cfg = _config(env_kwargs)
    if not isinstance(cfg.qbar_ratio, float) or cfg.q_absolute:
        raise FlutterInputError("run_episodes needs a fixed qbar_ratio (one condition)")
    cell = Cell(cfg.qbar_ratio, cfg.gust_intensity)
    eps, stats = run_batch(policy, cfg, [cell], int(episodes), duration, seed, record=(0,) if record else ())
    ep = eps[0]
    out = {**summarise(ep).to_json(), "seed": int(seed), "gust": cfg.gust, "gust_intensity_m_s": cfg.gust_intensity,
           "actuator": cfg.actuator, "episode_data": ep.to_json()}
    if record:
        h = stats.histories[0]
        out["history"] = {k: (v[:int(record)] if isinstance(v, list) else v) for k, v in h.items()}
    return out


def bisect_boundary(ok: Callable[[float], bool], lo: float, hi: float, tol: float, what: str) -> dict:
    """Largest q̄ ratio in [lo, hi] at which a deterministic test ``ok(ratio)`` holds (it holds
    below, fails above), by bisection to ``tol``; ``found`` False where it fails at ``lo`` or
    holds at ``hi`` (the small-signal boundaries)."""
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


def read_boundary(ratios: np.ndarray, survived: np.ndarray, n: int, level: float) -> dict:
    """The survival boundary of a curve: ratio r passes when the Wilson 95 % lower bound of
    survived[r] / n is ≥ ``level``; the boundary is the last passing ratio below the first
    failing one above the lowest passing ratio.  ``non_monotone``: ratios above the first
    failure that pass again, and pairs r_i < r_j whose survival intervals do not overlap
    the wrong way round (a significant rise with q̄)."""
    order = np.argsort(ratios)
    r, k = np.asarray(ratios, dtype=float)[order], np.asarray(survived, dtype=int)[order]
    ci = np.array([wilson_interval(int(x), n) for x in k])
    passes = ci[:, 0] >= level
    out = {"qbar_ratio": None, "found": False, "bracket": [None, None], "non_monotone": []}
    if not passes.any():
        out["note"] = f"no ratio passes (lowest {r[0]:g})"
        return out
    first = int(np.argmax(passes))
    fail_after = np.flatnonzero(~passes[first:])
    if fail_after.size == 0:
        out.update(qbar_ratio=float(r[-1]), bracket=[float(r[-1]), None],
                   note=f"survival holds up to the top of the ladder {r[-1]:g}")
    else:
        j = first + int(fail_after[0])
        out.update(qbar_ratio=float(r[j - 1]), found=True, bracket=[float(r[j - 1]), float(r[j])])
        again = [float(x) for x in r[j:][passes[j:]]]
        if again:
            out["non_monotone"].append({"kind": "passes again above the first failure", "qbar_ratios": again})
    rises = [[float(r[i]), float(r[jj])] for i in range(r.size) for jj in range(i + 1, r.size)
             if ci[jj, 0] > ci[i, 1]]
    if rises:
        out["non_monotone"].append({"kind": "survival significantly higher at the higher ratio",
                                    "pairs": rises[:20], "count": len(rises)})
    return out


def ladder_cells(protocol: EvaluationProtocol, seed: int = 0, ratios=None) -> list[Cell]:
    """The survival curve's coarse cells: every ratio of the protocol's ladder (or ``ratios``) at
    σ_w = 1 m/s, ``boundary_duration_s`` long, seeds ``seed + boundary_seed_offset`` on (they
    can share a batch with other cells)."""
    rs = protocol.ladder_ratios if ratios is None else np.round(np.asarray(ratios, dtype=float), 6)
    return [Cell(float(r), 1.0, duration_s=protocol.boundary_duration_s, seed=int(seed) + protocol.boundary_seed_offset,
                 episodes=protocol.boundary_episodes) for r in rs]


def refine_ratios(protocol: EvaluationProtocol, coarse: dict[float, int]) -> list[float]:
    """The ratios of the survival curve's refining batch: ``boundary_refine_step`` apart inside
    the bracket that the coarse survivor counts ``coarse`` (ratio → survivors) give, where it is
    wider than 1.5 steps (none where no boundary was found)."""
    b = read_boundary(np.array(list(coarse)), np.array(list(coarse.values())), protocol.boundary_episodes,
                      protocol.boundary_level)
    lo, hi = b["bracket"]
    st = protocol.boundary_refine_step
    if not b["found"] or hi - lo <= st * 1.5:
        return []
    return [float(r) for r in np.round(np.arange(lo + st, hi - st / 2, st), 6) if float(r) not in coarse]


def survival_curve(policy: Any, env_kwargs: dict | EnvConfig, protocol: EvaluationProtocol | None = None,
                   seed: int = 0, ratios: np.ndarray | None = None, refine: bool = True, progress=None,
                   coarse: dict[float, int] | None = None, bound: bool = False,
                   refined_steps: int | None = None) -> dict:
    """Survival against q̄ ratio of one law at one Mach number (σ_w = 1 m/s): the cells of
    :func:`ladder_cells` in one batch of ``boundary_episodes`` each (or their survivor counts
    ``coarse``, from a batch shared with other cells), then one batch at ``boundary_refine_step``
    between the last passing and the first failing ratio (:func:`refine_ratios`; with
    ``refined_steps``, ``coarse`` holds them already, run in that shared batch in that many env
    steps); the boundary by :func:`read_boundary` on the union.  Returns the curve (ratio,
    survivors, Wilson band), the boundary, its bracket and where the curve is not monotone."""
    p = PROTOCOL if protocol is None else protocol
    cfg = _config(env_kwargs).replace(gust_intensity=1.0)
    n, level = p.boundary_episodes, p.boundary_level
    ks: dict[float, int] = dict(coarse or {})
    env_steps = 0 if refined_steps is None else int(refined_steps)

    def run(cells):
        nonlocal env_steps
        eps, st = run_batch(policy, cfg, cells, n, p.boundary_duration_s, 0, progress=progress, bound=bound)
        env_steps += st.env_steps
        for c, e in zip(cells, eps):
            ks[c.qbar_ratio] = int(e.survived.sum())

    if coarse is None:
        run(ladder_cells(p, seed, ratios))
    fine = refine_ratios(p, ks) if refine and refined_steps is None else []
    if fine:
        run(ladder_cells(p, seed, fine))
    b = read_boundary(np.array(list(ks)), np.array(list(ks.values())), n, level)
    rs = sorted(ks)
    band = [wilson_interval(ks[r], n) for r in rs]
    return {**b, "episodes": n, "duration_s": p.boundary_duration_s, "level": level,
            "seed": int(seed) + p.boundary_seed_offset, "env_steps": env_steps,
            "curve": {"qbar_ratio": rs, "survived": [ks[r] for r in rs], "survival_rate": [ks[r] / n for r in rs],
                      "ci_low": [c[0] for c in band], "ci_high": [c[1] for c in band]}}
