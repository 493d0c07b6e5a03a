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
import math
import zipfile
from pathlib import Path

import numpy as np

from agents.certificate import observation_jacobian
from agents.controllers.interface import Controller, LinearizedController
from agents.learners.algorithms import get_algorithm
from flutter_env._validate import FlutterInputError
from flutter_env.envs.dynamics import OBS_BOUND
from flutter_env.files import check_inside

POLICY_FORMAT = "flutter_env-policy/1"
WEIGHTS = "policy.safetensors"
SPEC = "policy.json"
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Identity")


def activation_class(name: str):
    """torch.nn's activation class by name (the only callables a policy spec may name)."""
    import torch.nn as nn

    if name not in ACTIVATIONS:
        raise FlutterInputError(f"activation_fn must be one of {', '.join(ACTIVATIONS)}, got {name!r}")
    return getattr(nn, name)


def policy_kwargs_to_data(pk: dict) -> dict:
    """policy_kwargs as JSON data (activation classes by name); anything else non-literal is
    an error."""
    out = {}
    for k, v in (pk or {}).items():
        if k == "activation_fn":
            v = v if isinstance(v, str) else v.__name__
            activation_class(v)
        elif not _is_literal(v):
            raise FlutterInputError(f"policy_kwargs[{k!r}] must be a number, string, list or mapping, got {v!r}")
        out[k] = v
    return out


def policy_kwargs_from_data(data: dict) -> dict:
    """The inverse of :func:`policy_kwargs_to_data`."""
    out = dict(data or {})
    if "activation_fn" in out:
        out["activation_fn"] = activation_class(out["activation_fn"])
    return out


def _is_literal(v) -> bool:
    if isinstance(v, (bool, int, float, str)) or v is None:
        return not isinstance(v, float) or math.isfinite(v)
    if isinstance(v, (list, tuple)):
        return all(_is_literal(x) for x in v)
    if isinstance(v, dict):
        return all(isinstance(k, str) and _is_literal(x) for k, x in v.items())
    return False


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

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        o = (np.asarray(obs, dtype=np.float64) - self.obs_mean) / self._obs_sd
        return np.clip(o, -self.clip_obs, self.clip_obs).astype(np.float32)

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
        a = pol.unscale_action(a) if pol.squash_output else np.clip(a, -1.0, 1.0)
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
            z = np.concatenate([np.zeros(pol.lstm_hidden_state_shape) for _ in range(n)], axis=1)
            state = (z, z)
        starts = np.zeros(n, dtype=bool) if episode_start is None else np.asarray(episode_start).reshape(n)
        with torch.no_grad():
            hc = (torch.tensor(state[0], dtype=torch.float32), torch.tensor(state[1], dtype=torch.float32))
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

        if self.recurrent:
            return self._linearize_recurrent(obs_dim)
        return LinearizedController.static(observation_jacobian(self, np.zeros(obs_dim)))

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


def normalization_dict(vn) -> dict:
    """VecNormalize's frozen observation statistics as JSON data."""
    return {"mean": vn.obs_rms.mean.tolist(), "var": vn.obs_rms.var.tolist(), "epsilon": vn.epsilon,
            "clip_obs": vn.clip_obs}


def write_policy_folder(folder: Path, policy, algo: str, policy_name: str, policy_kwargs: dict,
                        normalization: dict, config: dict) -> None:
    """Write a policy folder's three files (module docstring) into ``folder``."""
    from safetensors.torch import save_file

    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu().contiguous() for k, v in policy.state_dict().items()}
    save_file(state, str(folder / WEIGHTS))
    spec = {"format": POLICY_FORMAT, "algo": algo, "policy": policy_name,
            "obs_dim": int(policy.observation_space.shape[0]), "action_dim": int(policy.action_space.shape[0]),
            "policy_kwargs": policy_kwargs_to_data(policy_kwargs), "normalization": normalization}
    (folder / SPEC).write_text(json.dumps(spec, indent=2))
    (folder / "config.json").write_text(json.dumps(config, indent=2, default=str))


def policy_folder(path: str | Path) -> Path:
    """The folder holding a policy: ``path`` itself, or a run folder's best/, else final/."""
    p = Path(path)
    if p.is_dir() and not (p / SPEC).is_file() and not (p / "model.zip").is_file():
        for sub in ("best", "final"):
            if (p / sub / SPEC).is_file() or (p / sub / "model.zip").is_file():
                return p / sub
    return p


#: the most parameters a policy file may declare (the shipped ones hold about 10 k)
MAX_PARAMETERS = 50_000_000


def check_sizes(spec: dict, weights: Path) -> None:
    """Before any network is built: the spec's observation size and layer widths are whole
    numbers in range, and the smallest network they describe (one chain obs_dim → widths →
    1) has no more parameters than the weights file holds (read from its header only)."""
    from safetensors import safe_open

    obs_dim = spec.get("obs_dim")
    if isinstance(obs_dim, bool) or not isinstance(obs_dim, int) or not 1 <= obs_dim <= 100_000:
        raise FlutterInputError(f"obs_dim must be an integer in [1, 100000], got {obs_dim!r}")
    with safe_open(str(weights), framework="pt") as f:
        held = sum(math.prod(f.get_slice(k).get_shape()) for k in f.keys())
    if held > MAX_PARAMETERS:
        raise FlutterInputError(f"{weights} holds {held} parameters, more than the {MAX_PARAMETERS} allowed")
    arch = (spec.get("policy_kwargs") or {}).get("net_arch", [64, 64])
    chains = list(arch.values()) if isinstance(arch, dict) else [arch]
    for chain in chains:
        if not isinstance(chain, list) or not all(isinstance(w, int) and not isinstance(w, bool) and 1 <= w
                                                  for w in chain):
            raise FlutterInputError(f"net_arch must list positive integer widths, got {arch!r}")
        sizes = [obs_dim, *chain, 1]
        need = sum(a * b for a, b in zip(sizes, sizes[1:]))
        if need > held:
            raise FlutterInputError(f"policy.json declares a network of at least {need} parameters (obs_dim "
                                    f"{obs_dim}, net_arch {arch}); {weights.name} holds {held}: not this policy")


def build_policy(spec: dict):
    """The policy network of a spec, freshly initialised (weights to be loaded)."""
    from gymnasium import spaces


    algo = get_algorithm(spec.get("algo", "ppo"))
    cls = algo.load_class()
    aliases = getattr(cls, "policy_aliases", {})
    name = spec.get("policy", "MlpPolicy")
    if name not in aliases:
        raise FlutterInputError(f"policy {name!r} is not one of {algo.name}'s: {', '.join(aliases)}")
    obs_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (int(spec["obs_dim"]),), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (int(spec.get("action_dim", 1)),), np.float32)
    return aliases[name](obs_space, act_space, lambda _: 0.0, **policy_kwargs_from_data(spec.get("policy_kwargs")))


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
        spec = json.loads((p / SPEC).read_text())
        if not isinstance(spec, dict) or spec.get("format") != POLICY_FORMAT:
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


def convert_sb3_zip(folder: str | Path) -> Path:
    """Convert an old policy folder (model.zip + normalization.json) to the data format in
    place, reading only the zip's JSON ``data`` (observation size, readable policy_kwargs)
    and its ``policy.pth`` state dict through ``torch.load(weights_only=True)``; the zip is
    then removed."""
    import io

    import torch

    p = Path(folder)
    try:
        with zipfile.ZipFile(p / "model.zip") as z:
            data = json.loads(z.read("data"))
            state = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - anything but a plain zip of JSON and weights is refused
        raise FlutterInputError(f"{p / 'model.zip'} is not a stable-baselines3 archive of JSON and a weights only "
                                f"state dict ({type(exc).__name__}: {str(exc)[:200]})") from None
    pk = {k: v for k, v in data.get("policy_kwargs", {}).items() if not k.startswith(":")}
    obs_dim = int(data["observation_space"]["_shape"][0])
    norm = json.loads((p / "normalization.json").read_text())
    cfg = json.loads((p / "config.json").read_text()) if (p / "config.json").is_file() else {}
    spec = {"format": POLICY_FORMAT, "algo": cfg.get("algo", "ppo"), "policy": "MlpPolicy", "obs_dim": obs_dim,
            "action_dim": 1, "policy_kwargs": policy_kwargs_to_data(pk), "normalization": norm}
    policy = build_policy(spec)
    policy.load_state_dict(state)
    write_policy_folder(p, policy, spec["algo"], "MlpPolicy", pk, norm, cfg)
    (p / "model.zip").unlink()
    (p / "normalization.json").unlink()
    return p


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description="convert an old stable-baselines3 policy folder to the data format")
    ap.add_argument("--convert", required=True, metavar="DIR")
    print(convert_sb3_zip(ap.parse_args().convert))
