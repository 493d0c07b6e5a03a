"""The evaluation protocol: how a law is judged, as one frozen record of numbers.

:class:`EvaluationProtocol` names the numbers every evaluator takes — design margin, episode
counts and lengths, seed ranges, the survival ladder, allowables — once, so that the CLI, the
suite, training and the law registry evaluate alike and ``results.json`` records them.  It sits
at the bottom of the library: reading it imports no runner (:mod:`flutter_env.evaluation.runs` holds
those).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from flutter_env._validate import FlutterInputError
from flutter_env.aeroelastic import published
from flutter_env.arguments import REALISTIC_SENSOR_NOISE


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
      search's trial score (:mod:`benchmarks.studies.search`): ``training_eval_episodes`` ×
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
