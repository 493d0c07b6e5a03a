"""Hyperparameter search spaces of the learners, and how a sampled point becomes a run's
hyperparameter entry.

A space is a tuple of :class:`Param` (a name and its distribution: ``log`` or ``uniform`` on
[low, high], ``int`` on [low, high], or ``choice`` of listed values), validated once when it is
built: an unknown name, an empty or inverted range and a non-finite bound are one-line errors
naming the parameter.  :data:`SPACES` holds each learner's default space (the hyperparameters
that matter for it); :func:`space_from_data` reads a user's space from JSON data
(``{"learning_rate": {"log": [1e-4, 1e-3]}, "n_epochs": {"int": [3, 10]},
"net_width": {"choice": [64, 128]}}``), each entry replacing the default one.

:func:`apply_params` turns a point into the algorithm's rl-zoo entry and the run's curriculum:

- ``learning_rate`` with ``lr_schedule`` (``constant`` | ``linear``: rl-zoo's ``lin_X``);
- ``minibatches`` (on-policy): the minibatch size is n_envs × n_steps / minibatches, so every
  point is a valid rollout shape;
- ``net_width``: two hidden layers of that width (the shipped laws' depth);
- ``log_std_init``: the initial action noise, log of its std in units of the command scale;
- ``norm_reward``: VecNormalize's reward scaling (observations are always normalised: they span
  1e-4 to 1e3 in SI units);
- ``use_sde`` (PPO): state-dependent exploration, a noise held over a rollout instead of drawn
  each step (white noise of std σ · δ_max a step asks the actuator for σ · δ_max / dt of rate);
- ``curriculum_qbar_ratio``, ``curriculum_survival``: the curriculum's start and threshold
  (:func:`agents.learners.run_config.check_curriculum`), searched only where the run draws its
  q̄ ratio (a range: the envelope);
- ``history`` (a memory law's k, :class:`agents.controllers.augmented.Augmentation`) and
  ``authority`` (a residual law's ε): searched only in a search of that kind, and handed to the
  run's augmentation, not to the learner (:func:`augmentation_params`);
- every other name is the algorithm's own constructor argument of that name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agents.learners.algorithms import get_algorithm
from agents.learners.zoo_yaml import policy_kwargs_data, read_yaml
from flutter_env._validate import FlutterInputError

KINDS = ("log", "uniform", "int", "choice")
#: names every learner understands (:func:`apply_params`)
COMMON = ("learning_rate", "lr_schedule", "gamma", "net_width", "norm_reward", "curriculum_qbar_ratio",
          "curriculum_survival")
#: the learner's own names beyond :data:`COMMON`
OWN = {
    "ppo": ("gae_lambda", "n_steps", "minibatches", "n_epochs", "clip_range", "log_std_init", "ent_coef", "use_sde"),
    "recurrent-ppo": ("gae_lambda", "n_steps", "minibatches", "n_epochs", "clip_range", "log_std_init",
                      "lstm_hidden_size", "use_sde"),
    "sac": ("batch_size", "tau", "train_freq", "gradient_steps", "learning_starts", "log_std_init"),
    "td3": ("batch_size", "tau", "train_freq", "gradient_steps", "learning_starts", "noise_std"),
}
#: names that only a run drawing its q̄ ratio searches
CURRICULUM = ("curriculum_qbar_ratio", "curriculum_survival")
#: the augmentation's names: a memory search's k, a residual search's ε (:func:`augmentation_params`)
AUGMENTATION = ("history", "authority")


@dataclass(frozen=True)
class Param:
    """One searched hyperparameter: ``kind`` log | uniform | int on [low, high], or choice of
    ``choices``."""

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    choices: tuple = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise FlutterInputError(f"search space {self.name}: kind must be one of {', '.join(KINDS)}, "
                                    f"got {self.kind!r}")
        if self.kind == "choice":
            if not isinstance(self.choices, tuple) or not self.choices:
                raise FlutterInputError(f"search space {self.name}: choice needs a non-empty list of values, "
                                        f"got {self.choices!r}")
            if len(set(map(repr, self.choices))) != len(self.choices):
                raise FlutterInputError(f"search space {self.name}: choice lists a value twice: {list(self.choices)}")
            for c in self.choices:
                if not isinstance(c, (bool, int, float, str)) or (isinstance(c, float) and not math.isfinite(c)):
                    raise FlutterInputError(f"search space {self.name}: choices must be finite numbers, booleans "
                                            f"or strings, got {c!r}")
            return
        for end in ("low", "high"):
            v = getattr(self, end)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FlutterInputError(f"search space {self.name}: {end} must be a finite number, got {v!r}")
        if not self.low < self.high:
            raise FlutterInputError(f"search space {self.name}: the range [{self.low}, {self.high}] is empty or "
                                    "inverted (need low < high)")
        if self.kind == "log" and not self.low > 0:
            raise FlutterInputError(f"search space {self.name}: a log range needs low > 0, got {self.low}")
        if self.kind == "int" and (int(self.low) != self.low or int(self.high) != self.high):
            raise FlutterInputError(f"search space {self.name}: an int range needs integer bounds, got "
                                    f"[{self.low}, {self.high}]")

    def suggest(self, trial):
        """The value an Optuna trial draws for this parameter."""
        if self.kind == "choice":
            return trial.suggest_categorical(self.name, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.name, int(self.low), int(self.high))
        return trial.suggest_float(self.name, float(self.low), float(self.high), log=self.kind == "log")

    def distribution(self):
        """Optuna's distribution of this parameter (a finished trial read back from the record)."""
        import optuna.distributions as d

        if self.kind == "choice":
            return d.CategoricalDistribution(list(self.choices))
        if self.kind == "int":
            return d.IntDistribution(int(self.low), int(self.high))
        return d.FloatDistribution(float(self.low), float(self.high), log=self.kind == "log")

    def contains(self, value) -> bool:
        if self.kind == "choice":
            return any(value == c and type(value) is type(c) for c in self.choices)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        return self.low <= value <= self.high and (self.kind != "int" or int(value) == value)

    def to_data(self) -> dict:
        return {self.kind: list(self.choices) if self.kind == "choice" else [self.low, self.high]}


def _p(name: str, kind: str, *values) -> Param:
    return Param(name, kind, choices=tuple(values)) if kind == "choice" else Param(name, kind, *values)


_PPO = (_p("learning_rate", "log", 5e-5, 3e-3), _p("lr_schedule", "choice", "constant", "linear"),
        _p("gamma", "uniform", 0.95, 0.999), _p("gae_lambda", "uniform", 0.8, 0.99),
        _p("n_steps", "choice", 64, 128, 256, 512, 1024), _p("minibatches", "choice", 1, 2, 4, 8),
        _p("n_epochs", "int", 3, 10), _p("clip_range", "uniform", 0.1, 0.3),
        _p("net_width", "choice", 32, 64, 128, 256), _p("log_std_init", "uniform", -3.5, -0.5),
        _p("norm_reward", "choice", True, False), _p("use_sde", "choice", False, True),
        _p("curriculum_qbar_ratio", "uniform", 1.0, 1.6), _p("curriculum_survival", "uniform", 0.25, 0.75))
_OFF = (_p("learning_rate", "log", 1e-4, 3e-3), _p("lr_schedule", "choice", "constant", "linear"),
        _p("gamma", "uniform", 0.95, 0.999), _p("batch_size", "choice", 256, 512, 1024),
        _p("tau", "log", 0.002, 0.05), _p("train_freq", "choice", 1, 4, 8),
        _p("gradient_steps", "choice", 1, 2, 4), _p("learning_starts", "choice", 1000, 10000),
        _p("net_width", "choice", 64, 128, 256), _p("norm_reward", "choice", True, False),
        _p("curriculum_qbar_ratio", "uniform", 1.0, 1.6), _p("curriculum_survival", "uniform", 0.25, 0.75))
#: each learner's default space (module docstring)
SPACES: dict[str, tuple[Param, ...]] = {
    "ppo": _PPO,
    "recurrent-ppo": tuple(p for p in _PPO if p.name != "net_width") + (
        _p("lstm_hidden_size", "choice", 32, 64, 128),),
    "sac": _OFF + (_p("log_std_init", "uniform", -3.5, -0.5),),
    "td3": _OFF + (_p("noise_std", "uniform", 0.02, 0.3),),
}
#: the augmentation's default ranges, added to a memory or a residual search's space: k of 2 to
#: 8 observations, ε of 0.02 to 0.5 of the command scale
AUGMENTATION_SPACE = {"history": _p("history", "int", 2, 8), "authority": _p("authority", "log", 0.02, 0.5)}


def _known(algo: str) -> tuple[str, ...]:
    if algo not in OWN:
        raise FlutterInputError(f"unknown algorithm {algo!r}; valid: {', '.join(OWN)}")
    return COMMON + OWN[algo] + AUGMENTATION


def check_space(algo: str, space: tuple[Param, ...]) -> tuple[Param, ...]:
    """``space`` for ``algo``, checked: every name known to the learner, none twice."""
    known = _known(algo)
    names = [p.name for p in space]
    for n in names:
        if n not in known:
            raise FlutterInputError(f"search space: unknown hyperparameter {n!r} for {algo}; valid: "
                                    f"{', '.join(known)}")
    if len(set(names)) != len(names):
        raise FlutterInputError(f"search space: a hyperparameter is listed twice: {names}")
    return tuple(space)


def space_from_data(algo: str, data, base: tuple[Param, ...] | None = None) -> tuple[Param, ...]:
    """A space from JSON data (module docstring): each entry replaces ``base``'s (default: the
    learner's :data:`SPACES`) parameter of that name or adds one; ``null`` drops it."""
    if not isinstance(data, dict):
        raise FlutterInputError(f"search space must be a mapping name -> {{kind: values}}, got {type(data).__name__}")
    out = {p.name: p for p in (SPACES[algo] if base is None and algo in SPACES else base or ())}
    _known(algo)
    for name, spec in data.items():
        if spec is None:
            out.pop(name, None)
            continue
        if not isinstance(spec, dict) or len(spec) != 1:
            raise FlutterInputError(f"search space {name}: expected one of {{kind: values}} with kind in "
                                    f"{', '.join(KINDS)}, got {spec!r}")
        (kind, values), = spec.items()
        if not isinstance(values, list):
            raise FlutterInputError(f"search space {name}: {kind} needs a list, got {values!r}")
        if kind == "choice":
            out[name] = Param(str(name), kind, choices=tuple(values))
        else:
            if len(values) != 2:
                raise FlutterInputError(f"search space {name}: {kind} needs [low, high], got {values!r}")
            out[name] = Param(str(name), kind, values[0], values[1])
    return check_space(algo, tuple(out.values()))


def space_to_data(space: tuple[Param, ...]) -> dict:
    return {p.name: p.to_data() for p in space}


def active(space: tuple[Param, ...], draws_qbar: bool, augmentation: str | None = None) -> tuple[Param, ...]:
    """The parameters a run searches: the curriculum's only where it draws its q̄ ratio; the
    augmentation's ``history`` only in a memory search and ``authority`` only in a residual one
    (``augmentation``: "history", "residual" or None), each added at its default range where the
    space lacks it."""
    wanted = {"history": "history", "residual": "authority"}.get(augmentation)
    out = tuple(p for p in space if (draws_qbar or p.name not in CURRICULUM)
                and (p.name not in AUGMENTATION or p.name == wanted))
    if wanted is not None and wanted not in {p.name for p in out}:
        out += (AUGMENTATION_SPACE[wanted],)
    return out


def augmentation_params(params: dict) -> tuple[dict, dict]:
    """(the learner's point, the augmentation's values) of a sampled point: ``history`` and
    ``authority`` go to the run's augmentation."""
    rest = {k: v for k, v in params.items() if k not in AUGMENTATION}
    return rest, {k: params[k] for k in AUGMENTATION if k in params}


def apply_params(algo: str, hp: dict, params: dict) -> tuple[dict, dict | None]:
    """(rl-zoo entry, curriculum) of a sampled point (module docstring) over the base entry ``hp``
    (:func:`agents.learners.run_config.load_hyperparams`'s raw YAML entry, policy_kwargs as data)."""
    known = _known(algo)
    for k in params:
        if k not in known:
            raise FlutterInputError(f"search point: unknown hyperparameter {k!r} for {algo}")
    hp = dict(hp)
    pk = dict(hp.get("policy_kwargs") or {})
    p = augmentation_params(params)[0]
    if "learning_rate" in p:
        lr = float(p.pop("learning_rate"))
        hp["learning_rate"] = f"lin_{lr!r}" if p.pop("lr_schedule", "constant") == "linear" else lr
    p.pop("lr_schedule", None)
    if "minibatches" in p:
        rollout = int(hp["n_envs"]) * int(p.get("n_steps", hp.get("n_steps")))
        hp["batch_size"] = rollout // int(p.pop("minibatches"))
    if "net_width" in p:
        w = int(p.pop("net_width"))
        pk["net_arch"] = [w, w]
    for k in ("log_std_init", "lstm_hidden_size"):
        if k in p:
            pk[k] = p.pop(k)
    if "norm_reward" in p:
        hp["normalize"] = {**(hp.get("normalize") or {"norm_obs": True}), "norm_reward": bool(p.pop("norm_reward"))}
    curriculum = None
    if "curriculum_qbar_ratio" in p or "curriculum_survival" in p:
        curriculum = {"qbar_ratio": float(p.pop("curriculum_qbar_ratio", 1.5)),
                      "survival": float(p.pop("curriculum_survival", 0.5))}
    for k, v in p.items():
        hp[k] = int(v) if isinstance(v, int) and not isinstance(v, bool) else v
    hp["policy_kwargs"] = pk
    return hp, curriculum


def shipped_point(algo: str, space: tuple[Param, ...], curriculum: dict, entry: str | None = None,
                  augmentation: dict | None = None) -> dict:
    """The point of ``space`` that :func:`apply_params` maps onto the algorithm's shipped entry
    (:func:`base_entry`, the hand-set values of ``entry``), ``curriculum`` and ``augmentation``
    (``history``, ``authority``): the inverse of :func:`apply_params`, a name absent from the
    entry read as the constructor's default. A value outside the searched range is a one-line
    error naming it."""
    import inspect

    hp = base_entry(algo, entry)
    pk = hp.get("policy_kwargs") or {}
    defaults = {k: v.default for k, v in inspect.signature(get_algorithm(algo).load_class()).parameters.items()
                if v.default is not inspect.Parameter.empty}
    lr = hp.get("learning_rate", defaults.get("learning_rate"))
    arch = pk.get("net_arch", [64, 64])
    arch = arch.get("pi", [64]) if isinstance(arch, dict) else arch
    norm = hp.get("normalize") or {}
    known = {
        "learning_rate": float(lr[4:]) if isinstance(lr, str) and lr.startswith("lin_") else float(lr),
        "lr_schedule": "linear" if isinstance(lr, str) and lr.startswith("lin_") else "constant",
        "net_width": int(arch[0]),
        "norm_reward": bool(norm.get("norm_reward", True)) if norm else False,
        "curriculum_qbar_ratio": float(curriculum["qbar_ratio"]),
        "curriculum_survival": float(curriculum["survival"]),
        "log_std_init": float(pk.get("log_std_init", 0.0)),
        "lstm_hidden_size": int(pk.get("lstm_hidden_size", 256)),
        **(augmentation or {}),
    }
    point = {}
    for p in space:
        if p.name in known:
            value = known[p.name]
        elif p.name == "minibatches":
            value = int(hp["n_envs"]) * int(hp.get("n_steps", defaults.get("n_steps"))) // int(hp["batch_size"])
        elif p.name in hp or p.name in defaults:
            value = hp.get(p.name, defaults.get(p.name))
        else:
            raise FlutterInputError(f"enqueue: {algo}'s shipped entry and constructor give no value for {p.name}")
        integral = p.kind == "int" or (p.kind == "choice" and all(type(c) is int for c in p.choices))
        if integral and isinstance(value, float) and value.is_integer():
            value = int(value)
        if p.kind in ("log", "uniform"):
            value = float(value)
        if not p.contains(value):
            raise FlutterInputError(f"enqueue: the shipped {algo} {p.name} = {value!r} lies outside the searched "
                                    f"{p.to_data()}")
        point[p.name] = value
    return point


def base_entry(algo: str, entry: str | None = None) -> dict:
    """The algorithm's shipped rl-zoo entry ``entry`` (an environment id; None: the file's first,
    the paper wing's) as data (policy_kwargs a mapping, normalize a dict)."""
    import ast

    data = read_yaml(get_algorithm(algo).hyperparams)
    if entry is not None and entry not in data:
        raise FlutterInputError(f"{get_algorithm(algo).hyperparams} has no entry {entry!r}; entries: {', '.join(data)}")
    hp = dict(data[entry] if entry is not None else next(iter(data.values())))
    hp["policy_kwargs"] = policy_kwargs_data(hp.get("policy_kwargs"))
    norm = hp.get("normalize", False)
    hp["normalize"] = ast.literal_eval(norm) if isinstance(norm, str) else norm
    return hp


__all__ = ["AUGMENTATION", "AUGMENTATION_SPACE", "Param", "SPACES", "active", "apply_params", "augmentation_params",
           "base_entry", "check_space", "shipped_point", "space_from_data",
           "space_to_data"]
