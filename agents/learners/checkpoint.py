"""Training snapshots that resume bit for bit, and atomic run-folder writes.

A snapshot, taken at a rollout boundary, holds everything the next rollout depends on:
policy and optimiser state, the environment copies' states and random generators (through
the batched twin's public :meth:`get_state`), the last observations, VecNormalize's running
statistics and discounted returns, VecMonitor's counters, torch's random state and numpy's
and Python's global ones (PPO shuffles its minibatches with numpy's).
"""

from __future__ import annotations

import copy
import json
import os
import pickle
import random
import shutil
import tempfile
from pathlib import Path

import numpy as np

from agents.controllers.learned import normalization_dict


def snapshot(model, vn, mon, base) -> dict:
    """The whole training state at this instant (module docstring)."""
    import torch

    return {"policy": copy.deepcopy(model.policy.state_dict()),
            "optimizer": copy.deepcopy(model.policy.optimizer.state_dict()),
            "num_timesteps": model.num_timesteps, "n_updates": model._n_updates,
            "last_obs": np.copy(model._last_obs),
            "last_original_obs": None if model._last_original_obs is None else np.copy(model._last_original_obs),
            "last_episode_starts": np.copy(model._last_episode_starts),
            "ep_info_buffer": list(model.ep_info_buffer), "torch_rng": torch.get_rng_state(),
            "numpy_rng": np.random.get_state(), "python_rng": random.getstate(),
            "vecnormalize": {"obs_rms": copy.deepcopy(vn.obs_rms), "ret_rms": copy.deepcopy(vn.ret_rms),
                             "returns": vn.returns.copy(), "old_obs": np.copy(vn.old_obs),
                             "old_reward": np.copy(vn.old_reward)},
            "monitor": {"episode_returns": mon.episode_returns.copy(), "episode_lengths": mon.episode_lengths.copy(),
                        "episode_count": mon.episode_count},
            "batch": base.get_state()}


def apply_snapshot(model, vn, mon, base, snap: dict, with_model: bool = True) -> None:
    """Restore a :func:`snapshot` (``with_model`` False: the model was loaded from its zip)."""
    import torch

    if with_model:
        model.policy.load_state_dict(snap["policy"])
        model.policy.optimizer.load_state_dict(snap["optimizer"])
        model.num_timesteps = snap["num_timesteps"]
        model._n_updates = snap["n_updates"]
    base.set_state(snap["batch"])
    v = snap["vecnormalize"]
    vn.obs_rms, vn.ret_rms = copy.deepcopy(v["obs_rms"]), copy.deepcopy(v["ret_rms"])
    vn.returns, vn.old_obs, vn.old_reward = v["returns"].copy(), np.copy(v["old_obs"]), np.copy(v["old_reward"])
    m = snap["monitor"]
    mon.episode_returns, mon.episode_lengths = m["episode_returns"].copy(), m["episode_lengths"].copy()
    mon.episode_count = m["episode_count"]
    model._last_obs = np.copy(snap["last_obs"])
    model._last_original_obs = None if snap["last_original_obs"] is None else np.copy(snap["last_original_obs"])
    model._last_episode_starts = np.copy(snap["last_episode_starts"])
    model.ep_info_buffer.clear()
    model.ep_info_buffer.extend(snap["ep_info_buffer"])
    torch.set_rng_state(snap["torch_rng"])
    np.random.set_state(snap["numpy_rng"])
    random.setstate(snap["python_rng"])


def atomic_dir(target: Path, write) -> None:
    """Write a folder's files into a temporary sibling, then rename it into place."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}."))
    os.chmod(tmp, 0o755)
    try:
        write(tmp)
        old = target.with_name(f".{target.name}.old")
        if target.exists():
            os.replace(target, old)
        os.replace(tmp, target)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def save_policy(folder: Path, model, vn, config: dict, extra: dict | None = None) -> None:
    """A policy folder (model.zip, normalization.json, config.json), atomically."""
    def write(tmp: Path) -> None:
        model.save(tmp / "model.zip")
        (tmp / "normalization.json").write_text(json.dumps(normalization_dict(vn)))
        (tmp / "config.json").write_text(json.dumps({**config, **(extra or {})}, indent=2, default=str))

    atomic_dir(folder, write)


def save_checkpoint(folder: Path, model, vn, config: dict, snap: dict) -> None:
    """The checkpoint folder of a snapshot: the model as it was at the snapshot (model.zip),
    the rest of the state (state.pkl), its normalisation and the run's config."""
    def write(tmp: Path) -> None:
        live = copy.deepcopy(model.policy.state_dict()), copy.deepcopy(model.policy.optimizer.state_dict())
        model.policy.load_state_dict(snap["policy"])
        model.policy.optimizer.load_state_dict(snap["optimizer"])
        n, u = model.num_timesteps, model._n_updates
        model.num_timesteps, model._n_updates = snap["num_timesteps"], snap["n_updates"]
        model.save(tmp / "model.zip")
        model.policy.load_state_dict(live[0])
        model.policy.optimizer.load_state_dict(live[1])
        model.num_timesteps, model._n_updates = n, u
        with open(tmp / "state.pkl", "wb") as fh:
            pickle.dump({k: v for k, v in snap.items() if k not in ("policy", "optimizer")}, fh)
        (tmp / "normalization.json").write_text(json.dumps({
            "mean": snap["vecnormalize"]["obs_rms"].mean.tolist(), "var": snap["vecnormalize"]["obs_rms"].var.tolist(),
            "epsilon": vn.epsilon, "clip_obs": vn.clip_obs}))
        (tmp / "config.json").write_text(json.dumps(config, indent=2, default=str))

    atomic_dir(folder, write)


def load_state(folder: Path) -> dict:
    """The pickled part of a checkpoint (everything but the model)."""
    with open(folder / "state.pkl", "rb") as fh:
        return pickle.load(fh)
