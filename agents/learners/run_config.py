"""A training run's configuration: hyperparameters from the algorithm's rl-zoo YAML, the
environment's arguments, the evaluation and checkpoint cadence, all resolved once and
recorded in the run folder's ``config.json`` (what ``--resume`` follows)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from agents.learners.algorithms import get_algorithm
from flutter_env import ENV_ID
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig, json_env_kwargs

# rl-zoo keys that configure the run, not the algorithm's constructor
ZOO_ONLY = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "frame_stack", "callback", "policy_kwargs",
            "vec_env_wrapper", "env_kwargs")
# arguments that set the flight condition: training's periodic evaluation drops them and
# evaluates at the environment's design condition
CONDITION_KWARGS = ("mach", "qbar_ratio", "qbar", "gust_intensity", "initial_tip")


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


def load_hyperparams(path: str | Path | None = None, env_id: str = ENV_ID, algo: str = "ppo") -> dict:
    """The hyperparameter entry of ``env_id`` in an rl-zoo YAML file (default: the algorithm's
    own), parsed: ``policy_kwargs`` evaluated (``dict`` and ``nn`` only), ``normalize`` a dict."""
    import yaml

    p = Path(path) if path is not None else get_algorithm(algo).hyperparams
    if not p.is_file():
        raise FlutterInputError(f"config file not found: {p}")
    data = yaml.safe_load(p.read_text())
    if env_id not in (data or {}):
        raise FlutterInputError(f"config {p} has no entry for {env_id!r}")
    hp = dict(data[env_id])
    import torch.nn as nn

    pk = hp.get("policy_kwargs", {})
    if isinstance(pk, str):
        pk = eval(pk, {"__builtins__": {}}, {"dict": dict, "nn": nn})  # noqa: S307 (rl-zoo convention, no builtins)
    hp["policy_kwargs"] = pk
    norm = hp.get("normalize", False)
    if isinstance(norm, str):
        import ast

        norm = ast.literal_eval(norm)
    hp["normalize"] = {"norm_obs": True, "norm_reward": True} if norm is True else (norm or {})
    return hp


def algorithm_kwargs(hp: dict) -> dict:
    """The algorithm constructor's keyword arguments from a hyperparameter entry (schedules
    resolved)."""
    kw = {k: v for k, v in hp.items() if k not in ZOO_ONLY}
    kw["learning_rate"] = schedule(kw.get("learning_rate", 3e-4))
    if "clip_range" in kw:
        kw["clip_range"] = schedule(kw["clip_range"])
    return kw


def new_run_config(algo: str, obs: str, timesteps: int | None, seed: int, n_envs: int | None,
                   config: str | Path | None, env_kwargs: dict | None, eval_every: int, eval_episodes: int,
                   eval_duration: float, checkpoint_every: int) -> dict:
    """The ``config.json`` of a new run (environment arguments validated here, before any
    training)."""
    hp = load_hyperparams(config, algo=algo)
    kw = json_env_kwargs({"observation": obs, **(env_kwargs or {})})
    EnvConfig.from_kwargs(**kw)  # fail now on a bad environment argument
    return {"env_id": ENV_ID, "algo": algo, "obs": obs, "seed": int(seed), "n_envs": int(n_envs or hp["n_envs"]),
            "timesteps": int(timesteps if timesteps is not None else hp["n_timesteps"]),
            "hyperparams": {k: v for k, v in hp.items() if k not in ("policy_kwargs",)},
            "policy_kwargs": repr(hp["policy_kwargs"]), "env_kwargs": kw,
            "config_file": None if config is None else str(config), "command": command_line(),
            "eval": {"every": eval_every, "episodes": eval_episodes, "duration_s": eval_duration},
            "checkpoint_every": checkpoint_every}


def evaluation_kwargs(env_kwargs: dict) -> dict:
    """Training's periodic evaluation runs at the design condition (the environment's
    defaults) on the training environment's definition: randomised or harsher training
    conditions do not move the yardstick."""
    return {k: v for k, v in env_kwargs.items() if k not in CONDITION_KWARGS}
