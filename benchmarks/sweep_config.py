"""A sweep's configuration (``flutter-bench sweep``): one frozen dataclass, validated once when
it is built, recorded as it is in the sweep's folder (``sweep.json``); its field metadata
generate the command's options (:func:`benchmarks.cli_args.dataclass_options`)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from agents.learners.algorithms import get_algorithm
from agents.learners.run_config import CHECKPOINT_EVERY
from benchmarks.cli_args import budget_arg
from benchmarks.split import SPLIT_PATH
from flutter_env._validate import FlutterInputError, check_count
from flutter_env.config import OBSERVATIONS
from flutter_env.evaluation import PROTOCOL
from flutter_env.files import write_text


def names_arg(text: str) -> tuple[str, ...]:
    """``a,b,c``: names, blanks dropped."""
    return tuple(v.strip() for v in str(text).split(",") if v.strip())


def pairs_arg(text: str) -> tuple[tuple[str, str], ...]:
    """``ALGO:OBS,...``: (algorithm, observation) pairs."""
    out = []
    for f in str(text).split(","):
        a, sep, o = f.strip().partition(":")
        if not sep or not a or not o:
            raise FlutterInputError(f"--families entry {f!r}: expected ALGO:OBS (e.g. sac:partial)")
        out.append((a, o))
    return tuple(out)


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep trains and how it judges (module docstring).  ``pairs`` replaces every
    algorithm × observation; ``timesteps`` is one budget or one per algorithm ({algo: steps};
    an algorithm not named trains its YAML's); ``train_env`` the train split's environment
    (default :data:`benchmarks.sweep.TRAIN_SPLIT`); ``curriculum`` every run's
    (:func:`agents.learners.train.train`)."""

    algos: tuple[str, ...] = field(default=("ppo",), metadata={"help": "comma-separated algorithms", "parse": names_arg,
                                                               "shown": "ppo"})
    observations: tuple[str, ...] = field(default=("partial",), metadata={
        "help": "comma-separated observation modes: full, partial, sensors", "parse": names_arg, "flag": "obs",
        "shown": "partial"})
    seeds: int = field(default=5, metadata={"help": "seeds per family", "low": 1})
    pairs: tuple[tuple[str, str], ...] | None = field(default=None, metadata={
        "help": "comma-separated ALGO:OBS pairs instead of every --algos × --obs (e.g. "
                "ppo:partial,sac:partial,recurrent-ppo:sensors)",
        "parse": pairs_arg, "flag": "families", "none": "every --algos × --obs"})
    timesteps: int | dict | None = field(default=None, metadata={
        "help": "environment steps a run: an integer >= 1, or ALGO=STEPS,... per algorithm", "parse": budget_arg,
        "none": "the algorithm's YAML"})
    n_envs: int | None = field(default=None, metadata={"help": "copies a run", "low": 1,
                                                       "none": "the algorithm's YAML"})
    train_env: dict | None = None  # from --train-qbar and --randomise (benchmarks.sweep.train_split)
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
            pairs = tuple((str(a), str(o)) for a, o in self.pairs)
            object.__setattr__(self, "pairs", pairs)
            object.__setattr__(self, "algos", tuple(dict.fromkeys(a for a, _ in pairs)))
            object.__setattr__(self, "observations", tuple(dict.fromkeys(o for _, o in pairs)))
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
        for name in ("n_envs", "episodes", "eval_every", "checkpoint_every", "n_resamples"):
            if getattr(self, name) is not None:
                check_count(name, getattr(self, name))
        if self.duration is not None and not float(self.duration) > 0:
            raise FlutterInputError(f"duration must be > 0 s, got {self.duration!r}")

    @property
    def families(self) -> list[tuple[str, str]]:
        """(algorithm, observation) of each family, in order."""
        return list(self.pairs) if self.pairs is not None else [(a, o) for a in self.algos for o in self.observations]

    def to_json(self) -> dict:
        return json.loads(json.dumps(asdict(self), default=str))

    def record(self, out: Path) -> None:
        """Write ``sweep.json`` (this configuration) into ``out``, atomically; the runs' and the
        evaluations' own records decide what a rerun may reuse."""
        write_text(Path(out) / "sweep.json", json.dumps(self.to_json(), indent=2) + "\n")


__all__ = ["SweepConfig", "names_arg", "pairs_arg"]
