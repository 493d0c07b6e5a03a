"""A training run's configuration: hyperparameters from the algorithm's rl-zoo YAML, the
environment's arguments, the evaluation and checkpoint cadence, all resolved once and
recorded in the run folder's ``config.json`` (what ``--resume`` follows)."""

from __future__ import annotations

import ast
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.controllers.augmented import HISTORY_MAX, RESIDUAL_BASES, Augmentation
from agents.controllers.policy_files import policy_kwargs_from_data, policy_kwargs_to_data
from agents.learners.algorithms import ALGORITHMS, get_algorithm
from agents.learners.zoo_yaml import ZOO_ONLY, _check_policy_kwargs, check_hyperparams, policy_kwargs_data, read_yaml
from flutter_env import ENV_ID
from flutter_env._validate import FlutterInputError, check_count, check_positive, check_range
from flutter_env.config import EnvConfig, check_qbar_ratio, json_env_kwargs
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import SCHEMA_VERSION
from flutter_env.tasks import design_condition, wing_task

# arguments that set the flight condition: training's periodic evaluation drops them and
# evaluates at the environment's design condition
CONDITION_KWARGS = ("mach", "qbar_ratio", "qbar", "gust_intensity", "initial_tip", "loop_gain", "loop_delay")


def command_line() -> str:
    """The command line that started this process, with the console script by name."""
    argv = list(sys.argv)
    if argv and Path(argv[0]).name == "flutter-bench":
        argv[0] = "flutter-bench"
    return " ".join(argv)


def schedule(value: Any):
    """rl-zoo's ``lin_X`` learning-rate schedules, else a constant."""
    if isinstance(value, str) and value.startswith("lin_"):
        v0 = float(value[4:])

        def linear(progress_remaining: float) -> float:
            return progress_remaining * v0

        return linear
    return float(value)


def hyperparams_entry(path: str | Path | None, algo: str, env_kwargs: dict) -> str:
    """The rl-zoo entry a run reads: that of the tier task on the run's wing where the file has
    one (rl-zoo keys entries by environment id: ``FlutterGoland-v0``), else ``FlutterSuppression-v0``'s."""
    tid = wing_task(env_kwargs.get("wing", "newsom"))
    data = read_yaml(Path(path) if path is not None else get_algorithm(algo).hyperparams)
    return tid if tid is not None and isinstance(data, dict) and tid in data else ENV_ID


def load_hyperparams(path: str | Path | None = None, env_id: str = ENV_ID, algo: str = "ppo") -> dict:
    """The hyperparameter entry of ``env_id`` in an rl-zoo YAML file (default: the algorithm's
    own), parsed as data (:func:`read_yaml`) and checked (:func:`check_hyperparams`):
    ``policy_kwargs`` (:func:`policy_kwargs_data`, activation classes resolved by name),
    ``normalize`` a dict."""
    p = Path(path) if path is not None else get_algorithm(algo).hyperparams
    data = read_yaml(p)
    if not isinstance(data, dict) or env_id not in data or not isinstance(data[env_id], dict):
        raise FlutterInputError(f"config {p} has no entry for {env_id!r}")
    hp = resolve_hyperparams(check_hyperparams(dict(data[env_id]), algo))
    _check_policy_kwargs(hp["policy_kwargs"], algo, hp.get("policy", "MlpPolicy"))
    return hp


def resolve_hyperparams(hp: dict) -> dict:
    """A hyperparameter entry with ``policy_kwargs`` as constructor arguments and
    ``normalize`` as VecNormalize's arguments."""
    hp = dict(hp)
    hp["policy_kwargs"] = policy_kwargs_from_data(policy_kwargs_data(hp.get("policy_kwargs")))
    norm = hp.get("normalize", False)
    if isinstance(norm, str):
        try:
            norm = ast.literal_eval(norm)
        except (ValueError, SyntaxError):
            raise FlutterInputError(f"normalize must be a mapping or true/false, got {norm!r}") from None
    hp["normalize"] = {"norm_obs": True, "norm_reward": True} if norm is True else (norm or {})
    if not isinstance(hp["normalize"], dict) or hp["normalize"].get("norm_obs", True) is not True:
        raise FlutterInputError(f"normalize must keep norm_obs true (the policy files carry the observation "
                                f"normalisation; the SI observations span 1e-4 to 1e3), got {hp['normalize']!r}")
    return hp


def recorded_hyperparams(cfg: dict) -> dict:
    """The resolved hyperparameters a run recorded in its config.json (what a resume uses)."""
    return resolve_hyperparams({**cfg["hyperparams"], "policy_kwargs": cfg.get("policy_kwargs")})


def algorithm_kwargs(hp: dict) -> dict:
    """The algorithm constructor's keyword arguments from a hyperparameter entry (schedules
    resolved)."""
    kw = {k: v for k, v in hp.items() if k not in ZOO_ONLY}
    kw["learning_rate"] = schedule(kw.get("learning_rate", 3e-4))
    if "clip_range" in kw:
        kw["clip_range"] = schedule(kw["clip_range"])
    if hp.get("noise_type"):  # rl-zoo's exploration noise of the deterministic off-policy learners
        from stable_baselines3.common.noise import NormalActionNoise

        if hp["noise_type"] != "normal":
            raise FlutterInputError(f"noise_type must be 'normal', got {hp['noise_type']!r}")
        std = float(hp.get("noise_std", 0.1))
        kw["action_noise"] = NormalActionNoise(np.zeros(1), std * np.ones(1))
    return kw


#: the hand-set curriculum of the shipped envelope laws (the sweep's default ``--curriculum 1.5:0.5``)
SHIPPED_CURRICULUM = {"qbar_ratio": 1.5, "survival": 0.5}


def check_curriculum(curriculum: dict | None, env_kwargs: dict) -> dict | None:
    """A run's curriculum, validated: ``{"qbar_ratio": q, "survival": s}`` trains with the q̄
    ratio fixed at q until a periodic evaluation survives a share >= s of its episodes, then
    with the run's own (randomised) q̄ ratio.  None: no curriculum."""
    if curriculum is None:
        return None
    if not isinstance(curriculum, dict) or set(curriculum) != {"qbar_ratio", "survival"}:
        raise FlutterInputError(f"curriculum must be {{'qbar_ratio': q, 'survival': s}}, got {curriculum!r}")

    q = check_qbar_ratio(curriculum["qbar_ratio"])
    s = check_range("curriculum survival", curriculum["survival"], 0.0, 1.0, low_open=True)
    if "qbar" in env_kwargs:
        raise FlutterInputError("a curriculum fixes the q̄ ratio; the run's environment fixes qbar (Pa) instead")
    return {"qbar_ratio": q, "survival": s}


#: steps between a run's checkpoints (its wall-time cadence: ``checkpoint_seconds``)
CHECKPOINT_EVERY = 200_000


@dataclass(frozen=True)
class TrainConfig:
    """A training run's options (every field's unit and range below), validated once, here;
    :meth:`run_config` is the ``config.json`` of the run folder, which a resume follows (never
    the YAML file again).

    - ``algo``: ppo | sac | td3 | recurrent-ppo; ``obs``: full | partial | sensors
    - ``timesteps``: environment steps in all (≥ 1; None: the YAML's ``n_timesteps``)
    - ``seed`` (≥ 0), ``n_envs`` copies of the twin (≥ 1; None: the YAML's)
    - ``config``: an rl-zoo YAML (None: ``agents/hyperparams/ALGO.yml``)
    - ``env_kwargs``: environment arguments (checked by :class:`flutter_env.config.EnvConfig`)
    - ``eval_every`` steps (≥ 1), ``eval_episodes`` (≥ 1) × ``eval_duration`` s (> 0): the
      periodic evaluation on the validation records
    - ``checkpoint_every`` steps (≥ 1) and ``checkpoint_seconds`` of wall time (> 0)
    - ``curriculum``: ``{"qbar_ratio": q, "survival": s}`` or None"""

    algo: str = field(default="ppo", metadata={"help": "learning algorithm", "choices": tuple(sorted(ALGORITHMS))})
    obs: str = field(default="partial", metadata={"help": "observation mode", "choices": ("full", "partial",
                                                                                       "sensors")})
    timesteps: int | None = field(default=None, metadata={"help": "environment steps in all", "low": 1,
                                                           "none": "the config's n_timesteps"})
    seed: int = field(default=0, metadata={"help": "the run's seed", "low": 0})
    n_envs: int | None = field(default=None, metadata={"help": "copies of the environment", "low": 1,
                                                        "none": "the config's n_envs"})
    config: str | Path | None = field(default=None, metadata={"help": "rl-zoo YAML",
                                                               "none": "agents/hyperparams/ALGO.yml"})
    env_kwargs: dict = field(default_factory=dict, metadata={"cli": False})
    eval_every: int = field(default=PROTOCOL.training_eval_every,
                            metadata={"help": "steps between evaluations", "low": 1})
    eval_episodes: int = field(default=PROTOCOL.training_eval_episodes,
                               metadata={"help": "episodes of each evaluation (fixed validation seeds)", "low": 1})
    eval_duration: float = field(default=PROTOCOL.training_eval_duration_s,
                                 metadata={"help": "length of an evaluation episode", "unit": "s"})
    checkpoint_every: int = field(default=CHECKPOINT_EVERY, metadata={"help": "steps between checkpoints", "low": 1})
    checkpoint_seconds: float = field(default=60.0, metadata={"help": "wall time between checkpoints (taken at the "
                                                                      "next rollout boundary)", "unit": "s"})
    curriculum: dict | None = field(default=None, metadata={"cli": False})
    history: int = field(default=1, metadata={"help": "observations the policy reads, the present one and the "
                                                      "previous ones with their actions (1: the present only)",
                                              "low": 1, "high": HISTORY_MAX})
    residual: str | None = field(default=None, metadata={"help": "learn a bounded correction on this classical law",
                                                         "choices": tuple(RESIDUAL_BASES),
                                                         "none": "none (the policy's action is the command)"})
    authority: float = field(default=0.25, metadata={"help": "a residual's largest correction", "high": 1.0,
                                                     "unit": "fraction of the command scale"})

    def __post_init__(self) -> None:
        get_algorithm(self.algo)
        check_count("seed", self.seed, 0)
        if self.n_envs is not None:
            check_count("n_envs", self.n_envs)
        if self.timesteps is not None:
            check_count("timesteps", self.timesteps)
        check_count("eval_every", self.eval_every)
        check_count("eval_episodes", self.eval_episodes)
        check_positive("eval_duration", self.eval_duration, "s")
        check_count("checkpoint_every", self.checkpoint_every)
        check_positive("checkpoint_seconds", self.checkpoint_seconds, "s")
        given = (self.env_kwargs or {}).get("observation", self.obs)
        if given != self.obs:
            raise FlutterInputError(f"--env-kwarg observation={given} contradicts --obs {self.obs}: name the "
                                    "observation once, with --obs")
        kw = json_env_kwargs({"observation": self.obs, **(self.env_kwargs or {})})
        EnvConfig.from_kwargs(**kw)  # fail now on a bad environment argument
        object.__setattr__(self, "curriculum", check_curriculum(self.curriculum, kw))
        object.__setattr__(self, "env_kwargs", kw)
        aug = self.augmentation
        if aug.residual is not None and RESIDUAL_BASES[aug.residual] != self.obs:
            raise FlutterInputError(f"residual {aug.residual!r} reads the {RESIDUAL_BASES[aug.residual]!r} "
                                    f"observation; obs is {self.obs!r}: pass --obs {RESIDUAL_BASES[aug.residual]}")

    @property
    def augmentation(self) -> Augmentation:
        """What the policy reads besides its observation (:mod:`agents.controllers.augmented`)."""
        return Augmentation(history=self.history, residual=self.residual, authority=self.authority)

    @classmethod
    def from_run_config(cls, cfg: dict) -> "TrainConfig":
        """The options a run folder's ``config.json`` records (:meth:`run_config`'s inverse),
        validated; a missing or mistyped entry is one line."""
        try:
            return cls(algo=cfg["algo"], obs=cfg["obs"], timesteps=cfg["timesteps"], seed=cfg["seed"],
                       n_envs=cfg["n_envs"], env_kwargs={k: v for k, v in cfg["env_kwargs"].items()
                                                         if k != "observation"},
                       eval_every=cfg["eval"]["every"], eval_episodes=cfg["eval"]["episodes"],
                       eval_duration=cfg["eval"]["duration_s"], checkpoint_every=cfg["checkpoint_every"],
                       checkpoint_seconds=cfg["checkpoint_seconds"], curriculum=cfg.get("curriculum"),
                       **asdict(Augmentation.from_data(cfg.get("augmentation"))))
        except (KeyError, TypeError, AttributeError) as exc:
            raise FlutterInputError(f"the recorded options are damaged ({type(exc).__name__}: {exc})") from None

    def run_config(self) -> dict:
        """The run folder's ``config.json`` (the YAML read once, into it)."""
        entry = hyperparams_entry(self.config, self.algo, self.env_kwargs)
        hp = load_hyperparams(self.config, env_id=entry, algo=self.algo)
        return {"schema_version": SCHEMA_VERSION, "env_id": ENV_ID, "hyperparams_entry": entry, "algo": self.algo,
                "obs": self.obs,
                "seed": int(self.seed),
                "n_envs": int(self.n_envs or hp["n_envs"]),
                "timesteps": int(self.timesteps if self.timesteps is not None else hp["n_timesteps"]),
                "hyperparams": {k: v for k, v in hp.items() if k not in ("policy_kwargs",)},
                "policy_kwargs": policy_kwargs_to_data(hp["policy_kwargs"]), "env_kwargs": self.env_kwargs,
                "config_file": None if self.config is None else str(self.config), "command": command_line(),
                "eval": {"every": self.eval_every, "episodes": self.eval_episodes, "duration_s": self.eval_duration},
                "checkpoint_every": self.checkpoint_every, "checkpoint_seconds": float(self.checkpoint_seconds),
                "curriculum": self.curriculum, "augmentation": self.augmentation.to_data()}


def new_run_config(algo: str, obs: str, timesteps: int | None, seed: int, n_envs: int | None,
                   config: str | Path | None, env_kwargs: dict | None, eval_every: int, eval_episodes: int,
                   eval_duration: float, checkpoint_every: int, checkpoint_seconds: float = 60.0,
                   curriculum: dict | None = None) -> dict:
    """The ``config.json`` of a new run (:class:`TrainConfig`, positionally)."""
    return TrainConfig(algo, obs, timesteps, seed, n_envs, config, dict(env_kwargs or {}), eval_every, eval_episodes,
                       eval_duration, checkpoint_every, checkpoint_seconds, curriculum).run_config()


def evaluation_kwargs(env_kwargs: dict) -> dict:
    """Training's periodic evaluation runs at the wing's design condition (the environment's
    defaults, or a tier task's own condition: :func:`flutter_env.tasks.design_condition`) on
    the training environment's definition: randomised or harsher training conditions do not
    move the yardstick."""
    kw = {k: v for k, v in env_kwargs.items() if k not in CONDITION_KWARGS}
    return {**kw, **design_condition(kw.get("wing", "newsom"))}
