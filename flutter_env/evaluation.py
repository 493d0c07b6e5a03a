"""The evaluation protocol, and the episode runs and survival curve every evaluator shares.

Every time-domain number goes through the engine (:func:`flutter_env.engine.run_batch`):
:func:`run_episodes` is one cell of it (training's periodic evaluation, quick checks), and
:func:`survival_curve` runs a law over a ladder of q̄ ratios in one batch and reads the
survival boundary from the curve.  :class:`EvaluationProtocol` names the numbers these take —
design margin, episode counts and lengths, seed offsets, the ladder, allowables — once, so
that the CLI, the suite and training evaluate alike and ``results.json`` records them.

A policy is any object with ``predict(obs, state, episode_start, deterministic)``; one that
also has ``for_env(env)`` is bound to the environment it runs in first (a linear law reads the
environment's observation layout and action scale that way; an observer is designed on it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np

from flutter_env import published
from flutter_env._validate import FlutterInputError
from flutter_env.config import REALISTIC_SENSOR_NOISE, EnvConfig
from flutter_env.engine import bind_policy, run_batch
from flutter_env.episodes import Cell, summarise


@dataclass(frozen=True)
class EvaluationProtocol:
    """How a law is judged (every field recorded in ``results.json`` → ``protocol``).

    - ``design_margin``: model-based laws are designed at this × the open-loop flutter q̄ of
      each Mach number and keep their design (the paper's 1.5).
    - ``ladder_episodes`` × ``ladder_duration_s``: the design-point evaluation of a law
      (``flutter-bench evaluate``'s default, the ladder).
    - ``cell_episodes`` × ``cell_duration_s``: each cell of the suite's grid.
    - ``training_eval_*``: the selection records — training's periodic evaluation, every
      ``training_eval_every`` steps, which picks a run's best checkpoint, and a hyperparameter
      search's trial score (:mod:`benchmarks.search`): ``training_eval_episodes`` ×
      ``training_eval_duration_s`` at the wing's design condition, seeds from
      ``training_eval_seed`` (validation range).  The reporting horizon (60 s, the ladder's)
      and 64 episodes: the 16 × 20 s used before could not tell candidates apart at 60 s
      (``docs/decisions.md``).
    - ``boundary_*``: the survival curve: ``boundary_episodes`` × ``boundary_duration_s`` at
      every q̄ ratio of ``boundary_ladder`` (low, high, step), seeds from the evaluation seed +
      ``boundary_seed_offset``, then one batch at ``boundary_refine_step`` between the last
      passing and the first failing ratio.  A ratio passes when the Wilson 95 % lower bound of
      its survival is ≥ ``boundary_level``; the survival boundary is the last passing ratio
      below the first failing one (:func:`survival_curve`).
    - ``linear_ceiling``: top of the small-signal (analytic) search (q̄ ratio).
    - seed ranges (each [low, high) of episode seeds, disjoint): ``training_seeds`` (training
      runs and their tuning trials), ``validation_seeds`` (every choice, for both sides: a
      learned run's best checkpoint and median seed, a classical law's weights, γ factor, rate
      weight; records from ``validation_seed``) and ``reporting_seeds`` (the suite, the ladder,
      the test split: what is reported; records from ``reporting_seed``).
    - one design protocol: a model-based law is designed once per Mach number, on the nominal
      model at the design point (``design_margin`` × q̄_F, nominal actuator and sensors), and
      frozen, as a learned law is trained and frozen; a redesign per test condition is shown
      only as a row labelled "oracle redesign".
    - ``sensor_noise``: the accelerometers' noise rms (m/s²) of every evaluation of a law on the
      ``sensors`` observation (suite cells, the ladder, the design choices; the test split sets
      its own per condition).
    - allowables: the paper's rms δ, δ̇ per m/s of gust; a wing's paper-equivalent
      allowables are these × its activity scale.

    Power of the counts (:func:`detectable_difference`: two-sided 95 %, power 80 %, normal
    approximation, independent samples at p = 0.5; pairing on common gust records only
    sharpens it): 100 episodes resolve a survival difference of 0.20, 200 episodes 0.14, 64
    episodes 0.25 (16, the earlier boundary count: 0.50).  A boundary ratio with 64 episodes
    passes (lower bound ≥ 0.5) from 40 survivors (62.5 %) on; with 16 only from 12 (75 %).
    """

    design_margin: float = published.DESIGN_MARGIN
    ladder_episodes: int = 200
    ladder_duration_s: float = 60.0
    cell_episodes: int = 100
    cell_duration_s: float = 20.0
    training_eval_every: int = 500_000
    training_eval_episodes: int = 64
    training_eval_duration_s: float = 60.0
    training_eval_seed: int = 10_000
    boundary_episodes: int = 64
    boundary_duration_s: float = 10.0
    boundary_level: float = 0.5
    boundary_seed_offset: int = 50_000
    boundary_ladder: tuple[float, float, float] = (0.5, 3.0, 0.05)
    boundary_refine_step: float = 0.01
    linear_ceiling: float = 5.0
    history_duration_s: float = 10.0
    training_seeds: tuple[int, int] = (0, 10_000)
    validation_seeds: tuple[int, int] = (10_000, 60_000)
    reporting_seeds: tuple[int, int] = (60_000, 1_000_000)
    validation_seed: int = 20_000
    reporting_seed: int = 100_000
    sensor_noise: float = REALISTIC_SENSOR_NOISE
    paper_allowable_delta_deg_per_mps: float = published.ALLOWABLE_RMS_DELTA_DEG
    paper_allowable_delta_rate_deg_s_per_mps: float = published.ALLOWABLE_RMS_RATE_DEG_S

    def __post_init__(self) -> None:
        ranges = sorted((self.training_seeds, self.validation_seeds, self.reporting_seeds))
        for (lo, hi), (lo2, _) in zip(ranges, ranges[1:]):
            if not 0 <= lo < hi <= lo2:
                raise FlutterInputError(f"seed ranges must be disjoint [low, high) intervals of integers >= 0, "
                                        f"got {ranges}")
        for name, rng in (("training_eval_seed", "validation"), ("validation_seed", "validation"),
                          ("reporting_seed", "reporting")):
            if self.seed_range(getattr(self, name)) != rng:
                raise FlutterInputError(f"{name} must lie in the {rng} seed range "
                                        f"{getattr(self, rng + '_seeds')}, got {getattr(self, name)}")

    def seed_range(self, seed: int, count: int = 1) -> str:
        """'training', 'validation' or 'reporting': the range holding seeds ``seed`` … ``seed +
        count - 1`` (with the survival curve's offset ones); 'mixed' where they straddle ranges,
        'none' beyond them."""
        found = set()
        for s in (int(seed), int(seed) + max(int(count), 1) - 1):
            hit = [n for n in ("training", "validation", "reporting")
                   if getattr(self, n + "_seeds")[0] <= s < getattr(self, n + "_seeds")[1]]
            found.add(hit[0] if hit else "none")
        return found.pop() if len(found) == 1 else "mixed"

    def observation_kwargs(self, observation: str) -> dict:
        """Environment arguments the protocol fixes for a law on ``observation``: the
        accelerometers' ``sensor_noise``."""
        return {"sensor_noise": self.sensor_noise} if observation == "sensors" else {}

    def to_json(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = list(v)
        return d

    @property
    def ladder_ratios(self) -> np.ndarray:
        """The coarse q̄ ratios of the survival curve."""
        lo, hi, step = self.boundary_ladder
        return np.round(np.arange(lo, hi + step / 2, step), 6)


def detectable_difference(n: int, p: float = 0.5, alpha: float = 0.05, power: float = 0.8) -> float:
    """Smallest survival difference two samples of ``n`` episodes resolve: (z_{1-α/2} + z_power)
    √(2 p (1 - p) / n)."""
    from scipy.stats import norm

    return float((norm.ppf(1 - alpha / 2) + norm.ppf(power)) * math.sqrt(2 * p * (1 - p) / n))


PROTOCOL = EvaluationProtocol()
#: the design condition every report leads with: Mach 0.9, the design margin × q̄_F, σ_w = 1 m/s
DESIGN_CONDITION = {"mach": 0.9, "qbar_ratio": published.DESIGN_MARGIN, "gust": 1.0}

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
    """Time-domain metrics (:data:`flutter_env.episodes.CELL_COLUMNS`) of a policy over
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
