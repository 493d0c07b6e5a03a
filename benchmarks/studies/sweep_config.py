"""A sweep's configuration (``flutter-bench sweep``): one frozen dataclass, validated once when
it is built, recorded as it is in the sweep's folder (``sweep.json``); its field metadata
generate the command's options (:func:`benchmarks.cli.args.dataclass_options`)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from agents.controllers.augmented import Augmentation
from agents.learners.algorithms import get_algorithm
from agents.learners.run_config import CHECKPOINT_EVERY, ENV_ID, load_hyperparams
from benchmarks.cli.args import budget_arg
from benchmarks.measure.split import SPLIT_PATH
from flutter_env._validate import FlutterInputError, check_count
from flutter_env.config import OBSERVATIONS
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import write_record


def names_arg(text: str) -> tuple[str, ...]:
    """``a,b,c``: names, blanks dropped; none, or one named twice, is refused."""
    names = tuple(v.strip() for v in str(text).split(",") if v.strip())
    if not names:
        raise FlutterInputError(f"expected a comma-separated list of names, got {text!r}")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise FlutterInputError(f"{', '.join(twice)} listed more than once: name each once")
    return names


def pairs_arg(text: str) -> tuple[tuple[str, ...], ...]:
    """``ALGO:OBS[:AUG],...``: (algorithm, observation) pairs, with the augmentation ``AUG``
    (``hK``, ``residual-BASE[@EPS]``: :meth:`agents.controllers.augmented.Augmentation.parse`)
    as a third entry where given."""
    out = []
    for f in str(text).split(","):
        parts = f.strip().split(":")
        if len(parts) not in (2, 3) or not all(parts):
            raise FlutterInputError(f"--families entry {f!r}: expected ALGO:OBS or ALGO:OBS:AUG (e.g. sac:partial, "
                                    "ppo:partial:h4, ppo:sensors:residual-lqg-gust)")
        if len(parts) == 3:
            Augmentation.parse(parts[2])
        out.append(tuple(parts))
    twice = sorted({":".join(p) for p in out if out.count(p) > 1})
    if twice:
        raise FlutterInputError(f"--families lists {', '.join(twice)} more than once: name each once")
    return tuple(out)


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep trains and how it judges (module docstring).  ``pairs`` replaces every
    algorithm × observation; ``timesteps`` is one budget or one per algorithm ({algo: steps};
    an algorithm not named trains its YAML's); ``train_env`` the train split's environment
    (default :data:`benchmarks.studies.sweep.TRAIN_SPLIT`); ``curriculum`` every run's
    (:func:`agents.learners.train.train`)."""

    algos: tuple[str, ...] = field(default=("ppo",), metadata={"help": "comma-separated algorithms", "parse": names_arg,
                                                               "shown": "ppo"})
    observations: tuple[str, ...] = field(default=("partial",), metadata={
        "help": "comma-separated observation modes: full, partial, sensors", "parse": names_arg, "flag": "obs",
        "shown": "partial"})
    seeds: int = field(default=5, metadata={"help": "seeds per family", "low": 1})
    pairs: tuple[tuple[str, ...], ...] | None = field(default=None, metadata={
        "help": "comma-separated ALGO:OBS[:AUG] families instead of every --algos × --obs (e.g. "
                "ppo:partial,sac:partial,recurrent-ppo:sensors; AUG hK a history of K observations, "
                "residual-BASE[@EPS] a correction on a classical law)",
        "parse": pairs_arg, "flag": "families", "none": "every --algos × --obs"})
    timesteps: int | dict | None = field(default=None, metadata={
        "help": "environment steps a run: an integer >= 1, or ALGO=STEPS,... per algorithm", "parse": budget_arg,
        "none": "the algorithm's YAML"})
    n_envs: int | None = field(default=None, metadata={"help": "copies a run", "low": 1,
                                                       "none": "the algorithm's YAML"})
    config: str | None = field(default=None, metadata={
        "help": "rl-zoo YAML of every run's hyperparameters (one algorithm only; e.g. a search's "
                "trials/NNNN/hyperparams.yml)", "none": "each algorithm's agents/hyperparams YAML"})
    train_env: dict | None = None  # from --train-qbar-ratio and --randomise (benchmarks.studies.sweep.train_split)
    curriculum: dict | None = None  # from --curriculum / --no-curriculum
    split_path: str = field(default=str(SPLIT_PATH), metadata={"help": "test split JSON", "flag": "split",
                                                               "shown": "benchmarks/test_split.json"})
    episodes: int | None = field(default=None, metadata={"help": "episodes a condition", "low": 1,
                                                         "none": "the split's"})
    duration: float | None = field(default=None, metadata={"help": "episode length", "unit": "s",
                                                           "none": "the split's"})
    eval_every: int = PROTOCOL.training_eval_every
    checkpoint_every: int = CHECKPOINT_EVERY
    n_resamples: int = 2000

    def __post_init__(self) -> None:
        if self.pairs is not None:
            pairs = tuple(tuple(str(x) for x in p) for p in self.pairs)
            object.__setattr__(self, "pairs", pairs)
            object.__setattr__(self, "algos", tuple(dict.fromkeys(p[0] for p in pairs)))
            object.__setattr__(self, "observations", tuple(dict.fromkeys(p[1] for p in pairs)))
        object.__setattr__(self, "algos", tuple(self.algos))
        object.__setattr__(self, "observations", tuple(self.observations))
        object.__setattr__(self, "split_path", str(self.split_path))
        for a in self.algos:
            get_algorithm(a)
        if isinstance(self.timesteps, dict):
            for a, n in self.timesteps.items():
                get_algorithm(a)
                check_count(f"timesteps for {a}", n)
        elif self.timesteps is not None:
            check_count("timesteps", self.timesteps)
        for o in self.observations:
            if o not in OBSERVATIONS:
                raise FlutterInputError(f"unknown observation {o!r}; valid: {', '.join(OBSERVATIONS)}")
        check_count("seeds", self.seeds)
        if self.config is not None:
            if len(self.algos) != 1:
                raise FlutterInputError(f"--config {self.config}: one YAML serves one algorithm; this sweep trains "
                                        f"{', '.join(self.algos)}")
            load_hyperparams(self.config, env_id=ENV_ID, algo=self.algos[0])  # fail now on a bad file
            object.__setattr__(self, "config", str(self.config))
        for name in ("n_envs", "episodes", "eval_every", "checkpoint_every", "n_resamples"):
            if getattr(self, name) is not None:
                check_count(name, getattr(self, name))
        if self.duration is not None and not float(self.duration) > 0:
            raise FlutterInputError(f"duration must be > 0 s, got {self.duration!r}")

    @property
    def families(self) -> list[tuple[str, str, Augmentation]]:
        """(algorithm, observation, augmentation) of each family, in order."""
        if self.pairs is None:
            return [(a, o, Augmentation()) for a in self.algos for o in self.observations]
        return [(p[0], p[1], Augmentation.parse(p[2] if len(p) == 3 else "")) for p in self.pairs]

    def to_json(self) -> dict:
        return json.loads(json.dumps(asdict(self), default=str))

    def record(self, out: Path) -> None:
        """Write ``sweep.json`` (this configuration) into ``out``, atomically; the runs' and the
        evaluations' own records decide what a rerun may reuse."""
        write_record(Path(out) / "sweep.json", self.to_json(), indent=2)


__all__ = ["SweepConfig", "names_arg", "pairs_arg"]
