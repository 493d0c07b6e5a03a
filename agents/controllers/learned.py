"""Learned laws: a trained stable-baselines3 policy network with its frozen observation
normalisation, stored as data.

A policy folder holds

    policy.safetensors   the policy network's weights (safetensors: tensors only, no code)
    policy.json          format, algorithm, policy class, observation size, policy_kwargs
                         (activation functions by name) and the observation normalisation
                         (VecNormalize's mean, variance, ε, clip)
    config.json          the run's resolved configuration (algorithm, environment arguments,
                         seed, command)

Loading reads JSON and safetensors only and rebuilds the network from its class and
arguments: nothing in a policy folder is unpickled, so a folder handed to a user cannot run
code.  A run folder resolves to its ``best/``, else ``final/``.  A folder in the old format
(stable-baselines3's ``model.zip``, whose entries are pickles) is refused with the command
that converts it (:func:`convert_sb3_zip`, which reads only the zip's JSON and its
``policy.pth`` state dict with ``torch.load(weights_only=True)``).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np

from agents.certificate import observation_jacobian
from agents.controllers.interface import Controller, LinearizedController
from agents.controllers.policy_files import (
    POLICY_FORMAT,
    SPEC,
    WEIGHTS,
    build_policy,
    check_sizes,
    convert_sb3_zip,
    policy_folder,
)
from flutter_env._validate import FlutterInputError
from flutter_env.envs.view import law_view
from flutter_env.records.files import check_inside, check_version


class LearnedPolicy(Controller):
    """A trained policy network.  ``predict(obs)`` normalises (o - μ)/√(σ² + ε), clipped to
    ±clip, and returns the deterministic action (the Gaussian's mean, clipped to [-1, 1]);
    ``mean_action(obs)`` is the same map in torch, for Jacobians."""

    def __init__(self, policy, mean: np.ndarray, var: np.ndarray, epsilon: float, clip_obs: float,
                 config: dict, path: Path | None = None, name: str | None = None):
        self.policy = policy
        self.obs_mean = np.asarray(mean, dtype=np.float64)
        self.obs_var = np.asarray(var, dtype=np.float64)
        self.epsilon = float(epsilon)
        self._obs_sd = np.sqrt(self.obs_var + self.epsilon)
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

    def for_env(self, env) -> "LearnedPolicy":
        """The policy itself, its input checked against the environment's observation first: a
        policy trained on another wing or observation mode is refused here, before any episode."""
        view = law_view(env)
        if int(self.obs_mean.size) != view.obs_dim:
            trained = self.env_kwargs
            raise FlutterInputError(
                f"law {self.name!r} reads {self.obs_mean.size} observation entries (trained on wing "
                f"{trained.get('wing', 'newsom')!r}, observation {self.observation!r}); this environment gives "
                f"{view.obs_dim} (wing {getattr(view.wing, 'name', view.wing)!r}, observation {view.observation!r})")
        return self

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        o = (np.asarray(obs, dtype=np.float64) - self.obs_mean) / self._obs_sd
        c = self.clip_obs  # np.clip's values, without its wrapper's cost per call
        return np.minimum(np.maximum(o, -c, out=o), c, out=o).astype(np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """The deterministic action: stable-baselines3's ``predict`` without its per-call mode
        switch and checks (which cost more than the network for small batches); the same
        operations otherwise (a PPO policy's Gaussian mean by the network's forward alone).
        Recurrent policies go through ``predict``."""
        if self.recurrent:
            return self._predict_recurrent(observation, state, episode_start)
        import torch

        o = self.normalize(observation)
        single = o.ndim == 1
        pol = self.policy
        with torch.no_grad():
            t = torch.as_tensor(o.reshape(1, -1) if single else o)
            if self._actor_ops is not None:
                a = t
                for f, args in self._actor_ops:
                    a = f(a, *args)
            else:
                a = pol._predict(t, deterministic=True)
        a = a.cpu().numpy().reshape(-1, 1)
        a = pol.unscale_action(a) if pol.squash_output else np.minimum(np.maximum(a, -1.0), 1.0)
        return (a[0] if single else a), state

    def _predict_recurrent(self, observation, state, episode_start):
        """sb3-contrib's ``RecurrentActorCriticPolicy.predict`` (deterministic) without its
        per-call mode switch: the same tensors and operations, the Gaussian's mean as the action."""
        import torch
        from stable_baselines3.common.policies import ActorCriticPolicy

        pol = self.policy
        o = self.normalize(observation)
        single = o.ndim == 1
        o = o.reshape(1, -1) if single else o
        n = o.shape[0]
        if state is None:
            shape = pol.lstm_hidden_state_shape  # (layers, 1, hidden): one copy's
            z = np.zeros((shape[0], n * shape[1], shape[2]), dtype=np.float32)
            state = (z, z)
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start).reshape(n)
        with torch.no_grad():
            hc = tuple(torch.as_tensor(np.asarray(h, dtype=np.float32)) for h in state)  # float32: no copy
            feats = super(ActorCriticPolicy, pol).extract_features(torch.as_tensor(o), pol.pi_features_extractor)
            latent, hc = pol._process_sequence(feats, hc, torch.tensor(starts, dtype=torch.float32), pol.lstm_actor)
            a = pol.action_net(pol.mlp_extractor.forward_actor(latent))
        a = np.clip(a.cpu().numpy().reshape(-1, 1), -1.0, 1.0)
        return (a[0] if single else a), (hc[0].cpu().numpy(), hc[1].cpu().numpy())

    @functools.cached_property
    def _actor_ops(self) -> list | None:
        """A PPO policy's deterministic action (its Gaussian mean) as the functions its modules
        call — flatten, then each Linear's ``F.linear`` and each activation — so that a small
        batch does not pay the modules' call overhead; None for any other structure."""
        import torch
        from stable_baselines3.common.distributions import DiagGaussianDistribution
        from stable_baselines3.common.torch_layers import FlattenExtractor

        pol = self.policy
        if hasattr(pol, "actor") or not isinstance(getattr(pol, "action_dist", None), DiagGaussianDistribution):
            return None
        net = getattr(pol.mlp_extractor, "policy_net", None)
        if not isinstance(pol.pi_features_extractor, FlattenExtractor) or not isinstance(net, torch.nn.Sequential):
            return None
        act = {torch.nn.Tanh: torch.tanh, torch.nn.ReLU: torch.relu}
        ops: list = [(torch.flatten, (1,))]
        for m in [*net, pol.action_net]:
            if isinstance(m, torch.nn.Linear):
                ops.append((torch.nn.functional.linear, (m.weight, m.bias)))
            elif type(m) in act:
                ops.append((act[type(m)], ()))
            else:
                return None
        return ops

    def mean_action(self, obs_t):
        """Torch: the unclipped mean action for raw observations ``obs_t`` (batch × n)."""
        import torch

        mu = torch.as_tensor(self.obs_mean, dtype=torch.float32)
        sd = torch.as_tensor(np.sqrt(self.obs_var + self.epsilon), dtype=torch.float32)
        o = torch.clamp((obs_t - mu) / sd, -self.clip_obs, self.clip_obs)
        pol = self.policy
        if hasattr(pol, "actor"):  # SAC, TD3: the deterministic (squashed) actor output
            return pol._predict(o, deterministic=True)
        if self.recurrent:  # the action at the zero (episode-start) memory; linearize() has the dynamic form
            import torch as _t

            lstm = pol.lstm_actor
            z = _t.zeros(lstm.num_layers, obs_t.shape[0], lstm.hidden_size)
            feats = pol.extract_features(o, pol.pi_features_extractor)
            out, _ = lstm(feats.unsqueeze(0), (z, z))
            return pol.action_net(pol.mlp_extractor.forward_actor(out.squeeze(0)))
        features = pol.extract_features(o, pol.pi_features_extractor)
        latent_pi = pol.mlp_extractor.forward_actor(features)
        return pol.action_net(latent_pi)

    @property
    def recurrent(self) -> bool:
        """An LSTM policy (RecurrentPPO): its memory is a controller state."""
        return hasattr(self.policy, "lstm_actor")

    def linearize(self, obs_dim: int) -> LinearizedController:
        """D_c = ∂a/∂o at o = 0 by autograd through the frozen normalisation; for an LSTM
        policy the full (A_c, B_c, C_c, D_c) at its trim memory (below)."""

        cache = self.__dict__.setdefault("_linearized", {})  # the network is frozen: one linearisation a size
        if obs_dim not in cache:
            cache[obs_dim] = (self._linearize_recurrent(obs_dim) if self.recurrent else
                              LinearizedController.static(observation_jacobian(self, np.zeros(obs_dim))))
        return cache[obs_dim]

    def _normalize_t(self, obs_t):
        import torch

        mu = torch.as_tensor(self.obs_mean, dtype=torch.float32)
        sd = torch.as_tensor(np.sqrt(self.obs_var + self.epsilon), dtype=torch.float32)
        return torch.clamp((obs_t - mu) / sd, -self.clip_obs, self.clip_obs)

    def _lstm_step(self, obs_t, h, c):
        """(mean action, h', c') of the actor LSTM for raw observations ``obs_t`` (1 × n):
        x_{k} = LSTM(o_k, x_{k-1}), a_k = head(x_k), as RecurrentPPO acts."""
        pol = self.policy
        feats = pol.extract_features(self._normalize_t(obs_t), pol.pi_features_extractor)
        out, (h2, c2) = pol.lstm_actor(feats.unsqueeze(0), (h, c))
        return pol.action_net(pol.mlp_extractor.forward_actor(out.squeeze(0))), h2, c2

    def _linearize_recurrent(self, obs_dim: int, iterations: int = 5000, tol: float = 1e-9) -> LinearizedController:
        """The LSTM's memory x = (h, c) as the controller state: its trim x* is the fixed point
        of x = LSTM(0, x) (iterated from zero), then by autograd at (x*, o = 0)
        A_c = ∂x'/∂x, B_c = ∂x'/∂o, C_c = ∂a/∂x, D_c = ∂a/∂o."""
        import torch
        from torch.autograd.functional import jacobian

        lstm = self.policy.lstm_actor
        shape = (lstm.num_layers, 1, lstm.hidden_size)
        n = int(np.prod(shape))
        o0 = torch.zeros(1, obs_dim)
        h, c = torch.zeros(shape), torch.zeros(shape)
        with torch.no_grad():
            for _ in range(iterations):
                _, h2, c2 = self._lstm_step(o0, h, c)
                done = float(torch.max(torch.abs(h2 - h)).item()) < tol and float(torch.max(torch.abs(c2 - c))) < tol
                h, c = h2, c2
                if done:
                    break

        def f(x, o):
            a, h2, c2 = self._lstm_step(o.reshape(1, -1), x[:n].reshape(shape), x[n:].reshape(shape))
            return torch.cat([h2.reshape(-1), c2.reshape(-1), a.reshape(-1)])

        Jx, Jo = jacobian(f, (torch.cat([h.reshape(-1), c.reshape(-1)]), o0.reshape(-1)))
        Jx, Jo = Jx.detach().numpy().astype(np.float64), Jo.detach().numpy().astype(np.float64)
        m = 2 * n
        return LinearizedController(A=Jx[:m], B=Jo[:m], C=Jx[m:], D=Jo[m:])


def load_learned(path: str | Path, name: str | None = None) -> LearnedPolicy:
    """A policy from a policy folder or a run folder (module docstring); any damaged or
    foreign file is an error naming it."""
    from safetensors.torch import load_file

    p = policy_folder(path)
    check_inside(p, SPEC, WEIGHTS, "config.json")
    if not (p / SPEC).is_file():
        if (p / "model.zip").is_file():
            raise FlutterInputError(
                f"{p} holds a stable-baselines3 model.zip, whose entries are pickles and are not loaded; convert "
                f"a folder you trust with: python -m agents.controllers.learned --convert {p}")
        raise FlutterInputError(f"no policy at {path}: expected {SPEC} and {WEIGHTS}")
    try:
        spec = check_version(json.loads((p / SPEC).read_text()), p / SPEC)
        if spec.get("format") != POLICY_FORMAT:
            raise ValueError(f"format is not {POLICY_FORMAT!r}")
        norm = spec["normalization"]
        check_sizes(spec, p / WEIGHTS)
        policy = build_policy(spec)
        policy.load_state_dict(load_file(str(p / WEIGHTS)))
    except FlutterInputError:
        raise
    except Exception as exc:  # noqa: BLE001 - any damage is reported by file
        raise FlutterInputError(f"policy folder {p} is damaged or not a policy: {type(exc).__name__}: {exc}") from None
    policy.set_training_mode(False)
    cfg_path = p / "config.json"  # the folder's own, never its parent's
    try:
        config = json.loads(cfg_path.read_text()) if cfg_path.is_file() else {}
    except (ValueError, UnicodeDecodeError) as exc:
        raise FlutterInputError(f"{cfg_path} is not valid JSON: {exc}") from None
    return LearnedPolicy(policy, norm["mean"], norm["var"], norm["epsilon"], norm["clip_obs"], config, p, name)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="convert an old stable-baselines3 policy folder to the data format")
    ap.add_argument("--convert", required=True, metavar="DIR")
    print(convert_sb3_zip(ap.parse_args().convert))
