"""The algorithm table (rl-baselines3-zoo's ``ALGOS``): a name → stable-baselines3 class and
its hyperparameter file in ``agents/hyperparams/``.  Adding an algorithm is one entry here and
one YAML file."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from flutter_env._validate import FlutterInputError

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "hyperparams"


@dataclass(frozen=True)
class Algorithm:
    """One learner: ``module:class`` of its stable-baselines3 (or sb3-contrib) class, its
    hyperparameter YAML, and whether it learns on-policy (rollouts; PPO) or off-policy."""

    name: str
    target: str
    hyperparams: Path
    on_policy: bool

    def load_class(self):
        module, cls = self.target.split(":")
        try:
            return getattr(importlib.import_module(module), cls)
        except ImportError:
            package = module.replace("_", "-")
            raise FlutterInputError(f"--algo {self.name} needs {package}: pip install {package}") from None


ALGORITHMS: dict[str, Algorithm] = {
    "ppo": Algorithm("ppo", "stable_baselines3:PPO", HYPERPARAMS_DIR / "ppo.yml", on_policy=True),
    "sac": Algorithm("sac", "stable_baselines3:SAC", HYPERPARAMS_DIR / "sac.yml", on_policy=False),
    "td3": Algorithm("td3", "stable_baselines3:TD3", HYPERPARAMS_DIR / "td3.yml", on_policy=False),
    "recurrent-ppo": Algorithm("recurrent-ppo", "sb3_contrib:RecurrentPPO", HYPERPARAMS_DIR / "recurrent_ppo.yml",
                               on_policy=True),
}


def get_algorithm(name: str) -> Algorithm:
    if name not in ALGORITHMS:
        raise FlutterInputError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]
