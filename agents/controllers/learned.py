"""Learned laws: a trained stable-baselines3 policy with its frozen observation normalisation.

A policy folder holds ``model.zip`` (the algorithm's saved model), ``normalization.json``
(VecNormalize's observation mean and variance, ε and the clip) and ``config.json`` (the
run's resolved configuration: algorithm, environment arguments, seed, command); a run
folder resolves to its ``best/``, else ``final/``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.controllers.interface import Controller, LinearizedController
from agents.learners.algorithms import get_algorithm
from flutter_env._validate import FlutterInputError


class LearnedPolicy(Controller):
    """A trained policy.  ``predict(obs)`` normalises (o - μ)/√(σ² + ε), clipped to ±clip,
    and returns the deterministic action (the Gaussian's mean, clipped to [-1, 1]);
    ``mean_action(obs)`` is the same map in torch, for Jacobians."""

    def __init__(self, model, mean: np.ndarray, var: np.ndarray, epsilon: float, clip_obs: float,
                 config: dict, path: Path | None = None, name: str | None = None):
        self.model = model
        self.obs_mean = np.asarray(mean, dtype=np.float64)
        self.obs_var = np.asarray(var, dtype=np.float64)
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)
        self.config = config
        self.path = path
        self.name = name or (str(path) if path is not None else "learned")

    @property
    def observation(self) -> str:
        return self.config.get("env_kwargs", {}).get("observation", "partial")

    @property
    def env_kwargs(self) -> dict:
        return dict(self.config.get("env_kwargs", {}))

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        o = (np.asarray(obs, dtype=np.float64) - self.obs_mean) / np.sqrt(self.obs_var + self.epsilon)
        return np.clip(o, -self.clip_obs, self.clip_obs).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return self.model.predict(self.normalize(observation), state, episode_start, deterministic=True)

    def mean_action(self, obs_t):
        """Torch: the unclipped mean action for raw observations ``obs_t`` (batch × n)."""
        import torch

        mu = torch.as_tensor(self.obs_mean, dtype=torch.float32)
        sd = torch.as_tensor(np.sqrt(self.obs_var + self.epsilon), dtype=torch.float32)
        o = torch.clamp((obs_t - mu) / sd, -self.clip_obs, self.clip_obs)
        pol = self.model.policy
        features = pol.extract_features(o, pol.pi_features_extractor)
        latent_pi = pol.mlp_extractor.forward_actor(features)
        return pol.action_net(latent_pi)

    def linearize(self, obs_dim: int) -> LinearizedController:
        """D_c = ∂a/∂o at o = 0 by autograd through the frozen normalisation."""
        from agents.certificate import observation_jacobian

        return LinearizedController.static(observation_jacobian(self, np.zeros(obs_dim)))


def normalization_dict(vn) -> dict:
    """VecNormalize's frozen observation statistics as JSON data."""
    return {"mean": vn.obs_rms.mean.tolist(), "var": vn.obs_rms.var.tolist(), "epsilon": vn.epsilon,
            "clip_obs": vn.clip_obs}


def policy_folder(path: str | Path) -> Path:
    """The folder holding model.zip: ``path`` itself, or a run folder's best/, else final/."""
    p = Path(path)
    if p.is_dir() and not (p / "model.zip").is_file():
        for sub in ("best", "final"):
            if (p / sub / "model.zip").is_file():
                return p / sub
    return p


def load_learned(path: str | Path, name: str | None = None) -> LearnedPolicy:
    """A policy from a policy folder or a run folder (module docstring)."""
    p = policy_folder(path)
    if not (p / "model.zip").is_file():
        raise FlutterInputError(f"no policy at {path}: expected model.zip and normalization.json")
    norm = json.loads((p / "normalization.json").read_text())
    cfg_path = p / "config.json" if (p / "config.json").is_file() else p.parent / "config.json"
    config = json.loads(cfg_path.read_text()) if cfg_path.is_file() else {}
    algo = get_algorithm(config.get("algo", "ppo"))
    model = algo.load_class().load(p / "model.zip", device="cpu")
    return LearnedPolicy(model, norm["mean"], norm["var"], norm["epsilon"], norm["clip_obs"], config, p, name)
