"""The policy folder's data format (no pickle anywhere): ``policy.json`` (the network's spec and
the frozen observation normalisation), ``policy.safetensors`` (the weights) and ``config.json``
(the run's options); the spec's sizes checked against the weights before any network is built,
and the one-way conversion of an old stable-baselines3 folder."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path

import numpy as np

from agents.learners.algorithms import get_algorithm
from flutter_env._validate import FlutterInputError
from flutter_env.envs.observation import OBS_BOUND
from flutter_env.records.files import user_mode, write_record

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
    user_mode(folder / WEIGHTS)  # safetensors writes 0600: a policy folder handed on must be readable
    spec = {"format": POLICY_FORMAT, "algo": algo, "policy": policy_name,
            "obs_dim": int(policy.observation_space.shape[0]), "action_dim": int(policy.action_space.shape[0]),
            "policy_kwargs": policy_kwargs_to_data(policy_kwargs), "normalization": normalization}
    if getattr(policy, "use_sde", False):  # gSDE's log_std has another shape: the policy is built with it
        spec["use_sde"] = True
    write_record(folder / SPEC, spec, indent=2)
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
    sde = spec.get("use_sde", False)
    if not isinstance(sde, bool):
        raise FlutterInputError(f"use_sde must be true or false, got {sde!r}")
    kw = {"use_sde": True} if sde else {}
    return aliases[name](obs_space, act_space, lambda _: 0.0, **policy_kwargs_from_data(spec.get("policy_kwargs")),
                         **kw)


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
