"""Training snapshots that resume bit for bit, stored as data, in two generations.

A snapshot, taken at a rollout boundary, holds everything the next rollout depends on:
policy and optimiser state, the environment copies' states and random generators (through
the batched twin's public :meth:`get_state`), the last observations, VecNormalize's running
statistics and discounted returns, VecMonitor's counters, torch's random state and numpy's
and Python's global ones (PPO shuffles its minibatches with numpy's).

On disk a checkpoint folder holds no pickle:

    policy.safetensors   policy weights                    (safetensors)
    optimizer.pt         optimiser state dict              (read with torch.load(weights_only=True))
    state.npz            every array                       (read with allow_pickle=False)
    state.json           every scalar, list and generator state
    config.json          the run's configuration
    manifest.json        SHA-256 of each file above, written last

A new checkpoint is written to a temporary folder and renamed into place; the one it
replaces is kept as ``checkpoint.prev`` until the next.  Loading checks the manifest and
falls back to the previous generation, naming the damaged file, when the newest one is
incomplete or altered.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import random
import shutil
import sys
import tempfile
from collections import deque
from pathlib import Path

import numpy as np
from stable_baselines3.common.save_util import recursive_getattr

from agents.controllers.policy_files import normalization_dict, write_policy_folder
from agents.learners.zoo_yaml import policy_kwargs_data
from flutter_env._validate import FlutterInputError
from flutter_env.records.files import check_inside, user_mode

FILES = ("policy.safetensors", "optimizer.pt", "state.npz", "state.json", "config.json")


RB_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def _torch_variables(model) -> list[str]:
    """Names of the model's bare tensors saved beside its state dicts (SAC's log_ent_coef)."""
    return list(model._get_torch_save_params()[1])


def snapshot(model, vn, mon, base, torch_rng=None) -> dict:
    """The whole training state at this instant (module docstring).  Off-policy learners add
    their replay buffer, episode counter and bare tensors; every optimiser's state is kept
    by its attribute name (``policy.optimizer`` for PPO; ``actor.optimizer``,
    ``critic.optimizer``, ``ent_coef_optimizer`` for SAC).  ``torch_rng``: the generator's
    state to record in place of the present one (gSDE: the state before the rollout's
    exploration matrix was drawn, so that a resume draws the same matrix)."""
    import torch

    params = copy.deepcopy(model.get_parameters())
    policy = params.pop("policy")
    snap = {"policy": policy, "optimizer": params,
            "tensors": {n: recursive_getattr(model, n).detach().clone() for n in _torch_variables(model)},
            "num_timesteps": model.num_timesteps, "n_updates": model._n_updates,
            "last_obs": np.copy(model._last_obs),
            "last_original_obs": None if model._last_original_obs is None else np.copy(model._last_original_obs),
            "last_episode_starts": np.copy(model._last_episode_starts),
            "ep_info_buffer": [dict(e) for e in model.ep_info_buffer],
            "torch_rng": torch.get_rng_state() if torch_rng is None else torch_rng.clone(),
            "numpy_rng": np.random.get_state(), "python_rng": random.getstate(),
            "vecnormalize": {"obs_rms": copy.deepcopy(vn.obs_rms), "ret_rms": copy.deepcopy(vn.ret_rms),
                             "returns": vn.returns.copy(), "old_obs": np.copy(vn.old_obs),
                             "old_reward": np.copy(vn.old_reward)},
            "monitor": {"episode_returns": mon.episode_returns.copy(), "episode_lengths": mon.episode_lengths.copy(),
                        "episode_count": mon.episode_count},
            "batch": base.get_state()}
    if hasattr(mon.venv, "augmentation"):  # a history or residual law's memory (agents.learners.augment_env)
        snap["augmentation"] = mon.venv.get_state()
    lstm = getattr(model, "_last_lstm_states", None)
    if lstm is not None:  # RecurrentPPO: the actor's and critic's (h, c) at the boundary
        snap["lstm"] = [t.detach().clone() for pair in lstm for t in pair]
    rb = getattr(model, "replay_buffer", None)
    if rb is not None:
        snap["replay_buffer"] = {"pos": int(rb.pos), "full": bool(rb.full),
                                 **{k: np.copy(getattr(rb, k)) for k in RB_FIELDS}}
        snap["episode_num"] = int(model._episode_num)
    return snap


def apply_snapshot(model, vn, mon, base, snap: dict) -> None:
    """Restore a :func:`snapshot` onto a freshly built model and its environment."""
    import torch

    opt = snap["optimizer"]
    if "param_groups" in opt:  # a checkpoint of the first format: PPO's one optimiser
        opt = {"policy.optimizer": opt}
    model.set_parameters({"policy": snap["policy"], **opt}, exact_match=True, device="cpu")
    for name, value in (snap.get("tensors") or {}).items():
        with torch.no_grad():
            recursive_getattr(model, name).copy_(value)
    if snap.get("lstm") is not None:
        from sb3_contrib.common.recurrent.type_aliases import RNNStates

        h = [t.clone() for t in snap["lstm"]]
        model._last_lstm_states = RNNStates((h[0], h[1]), (h[2], h[3]))
    rb = snap.get("replay_buffer")
    if rb is not None:
        buf = model.replay_buffer
        for k in RB_FIELDS:
            getattr(buf, k)[...] = rb[k]
        buf.pos, buf.full = int(rb["pos"]), bool(rb["full"])
        model._episode_num = int(snap["episode_num"])
    model.num_timesteps = snap["num_timesteps"]
    model._n_updates = snap["n_updates"]
    base.set_state(snap["batch"])
    if hasattr(mon.venv, "augmentation"):
        mon.venv.set_state(snap["augmentation"])
    v = snap["vecnormalize"]
    vn.obs_rms, vn.ret_rms = copy.deepcopy(v["obs_rms"]), copy.deepcopy(v["ret_rms"])
    vn.returns, vn.old_obs, vn.old_reward = v["returns"].copy(), np.copy(v["old_obs"]), np.copy(v["old_reward"])
    m = snap["monitor"]
    mon.episode_returns, mon.episode_lengths = m["episode_returns"].copy(), m["episode_lengths"].copy()
    mon.episode_count = m["episode_count"]
    model._last_obs = np.copy(snap["last_obs"])
    model._last_original_obs = None if snap["last_original_obs"] is None else np.copy(snap["last_original_obs"])
    model._last_episode_starts = np.copy(snap["last_episode_starts"])
    window = model._stats_window_size
    model.ep_info_buffer = deque(snap["ep_info_buffer"], maxlen=window)
    model.ep_success_buffer = deque(maxlen=window)
    torch.set_rng_state(snap["torch_rng"])
    np.random.set_state(snap["numpy_rng"])
    random.setstate(snap["python_rng"])


# -- snapshot <-> (JSON, arrays) ------------------------------------------------------------------

def _rms_out(r, key: str, arrays: dict) -> dict:
    arrays[f"{key}.mean"], arrays[f"{key}.var"] = np.asarray(r.mean), np.asarray(r.var)
    return {"count": float(r.count)}


def _rms_in(key: str, meta: dict, arrays) -> object:
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    mean = np.array(arrays[f"{key}.mean"])
    r = RunningMeanStd(shape=mean.shape)
    r.mean, r.var, r.count = mean, np.array(arrays[f"{key}.var"]), float(meta["count"])
    return r


#: the core's per-copy arrays a checkpoint keeps where the core has them (sensor noise, each
#: copy's drawn actuator, the loop perturbation's buffer)
CORE_EXTRA = ("meas_noise", "sblocks", "actuator_draws", "loop_buffer")


def encode(snap: dict) -> tuple[dict, dict]:
    """(JSON-able scalars, arrays) of a snapshot's non-network part."""
    arrays: dict = {}
    for k in ("last_obs", "last_episode_starts"):
        arrays[k] = np.asarray(snap[k])
    if snap["last_original_obs"] is not None:
        arrays["last_original_obs"] = np.asarray(snap["last_original_obs"])
    arrays["torch_rng"] = snap["torch_rng"].numpy()
    name, keys, pos, has_gauss, cached = snap["numpy_rng"]
    arrays["numpy_rng.keys"] = np.asarray(keys)
    v = snap["vecnormalize"]
    for k in ("returns", "old_obs", "old_reward"):
        arrays[f"vecnormalize.{k}"] = np.asarray(v[k])
    m = snap["monitor"]
    arrays["monitor.episode_returns"], arrays["monitor.episode_lengths"] = m["episode_returns"], m["episode_lengths"]
    b = snap["batch"]
    core = b["core"]
    for k in ("v", "delta", "delta_rate", "w_white", "steps", "ptr", "blocks"):
        arrays[f"core.{k}"] = core[k]
    arrays["batch.clipped_actions"], arrays["batch.episode_returns"] = b["clipped_actions"], b["episode_returns"]
    for k in CORE_EXTRA:
        if k in core:
            arrays[f"core.{k}"] = np.asarray(core[k])
    for tname, t in (snap.get("tensors") or {}).items():
        arrays[f"tensor.{tname}"] = t.detach().cpu().numpy()
    rb = snap.get("replay_buffer")
    if rb is not None:
        for k in RB_FIELDS:
            arrays[f"rb.{k}"] = rb[k]
    for i, t in enumerate(snap.get("lstm") or []):
        arrays[f"lstm.{i}"] = t.detach().cpu().numpy()
    for k, x in (snap.get("augmentation") or {}).items():
        arrays[f"augmentation.{k}"] = np.asarray(x)
    meta = {"num_timesteps": int(snap["num_timesteps"]), "n_updates": int(snap["n_updates"]),
            "ep_info_buffer": [{k: float(x) if isinstance(x, (float, np.floating)) else int(x) for k, x in e.items()}
                               for e in snap["ep_info_buffer"]],
            "numpy_rng": {"name": name, "pos": int(pos), "has_gauss": int(has_gauss), "cached": float(cached)},
            "python_rng": [snap["python_rng"][0], list(snap["python_rng"][1]), snap["python_rng"][2]],
            "obs_rms": _rms_out(v["obs_rms"], "obs_rms", arrays), "ret_rms": _rms_out(v["ret_rms"], "ret_rms", arrays),
            "episode_count": int(m["episode_count"]),
            "core": {"rngs": core["rngs"], "conditions": core["conditions"], "srngs": core.get("srngs"),
                     "loop": core.get("loop")},
            "has_last_original_obs": snap["last_original_obs"] is not None,
            "tensors": sorted(snap.get("tensors") or {}),
            "replay_buffer": None if rb is None else {"pos": rb["pos"], "full": rb["full"]},
            "episode_num": snap.get("episode_num"), "lstm": len(snap.get("lstm") or []),
            "augmentation": None if snap.get("augmentation") is None else sorted(snap["augmentation"])}
    return meta, arrays


def decode(meta: dict, arrays, policy: dict, optimizer: dict) -> dict:
    """The inverse of :func:`encode` (with the network's state dicts)."""
    import torch

    a = {k: np.array(arrays[k]) for k in arrays.files}
    nr = meta["numpy_rng"]
    py = meta["python_rng"]
    extra: dict = {"tensors": {n: torch.from_numpy(a[f"tensor.{n}"]) for n in meta.get("tensors", [])}}
    if meta.get("replay_buffer") is not None:
        extra["replay_buffer"] = {**meta["replay_buffer"], **{k: a[f"rb.{k}"] for k in RB_FIELDS}}
        extra["episode_num"] = meta["episode_num"]
    if meta.get("lstm"):
        extra["lstm"] = [torch.from_numpy(a[f"lstm.{i}"]) for i in range(int(meta["lstm"]))]
    if meta.get("augmentation") is not None:
        extra["augmentation"] = {k: a[f"augmentation.{k}"] for k in meta["augmentation"]}
    core_extra = {k: a[f"core.{k}"] for k in CORE_EXTRA if f"core.{k}" in a}
    for k in ("srngs", "loop"):
        if meta["core"].get(k) is not None:
            core_extra[k] = meta["core"][k]
    return {**extra, "policy": policy, "optimizer": optimizer, "num_timesteps": meta["num_timesteps"],
            "n_updates": meta["n_updates"], "last_obs": a["last_obs"],
            "last_original_obs": a["last_original_obs"] if meta["has_last_original_obs"] else None,
            "last_episode_starts": a["last_episode_starts"], "ep_info_buffer": meta["ep_info_buffer"],
            "torch_rng": torch.from_numpy(a["torch_rng"]),
            "numpy_rng": (nr["name"], a["numpy_rng.keys"], nr["pos"], nr["has_gauss"], nr["cached"]),
            "python_rng": (py[0], tuple(py[1]), py[2]),
            "vecnormalize": {"obs_rms": _rms_in("obs_rms", meta["obs_rms"], arrays),
                             "ret_rms": _rms_in("ret_rms", meta["ret_rms"], arrays),
                             "returns": a["vecnormalize.returns"], "old_obs": a["vecnormalize.old_obs"],
                             "old_reward": a["vecnormalize.old_reward"]},
            "monitor": {"episode_returns": a["monitor.episode_returns"],
                        "episode_lengths": a["monitor.episode_lengths"], "episode_count": meta["episode_count"]},
            "batch": {"core": {**{k: a[f"core.{k}"] for k in ("v", "delta", "delta_rate", "w_white", "steps", "ptr",
                                                                 "blocks")},
                               "rngs": meta["core"]["rngs"], "conditions": meta["core"]["conditions"], **core_extra},
                      "clipped_actions": a["batch.clipped_actions"], "episode_returns": a["batch.episode_returns"]}}


# -- folders ----------------------------------------------------------------------------------------

def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def atomic_dir(target: Path, write, keep_previous: bool = False) -> None:
    """Write a folder's files into a temporary sibling, then rename it into place; with
    ``keep_previous`` the folder it replaces becomes ``<target>.prev`` (the generation
    before is removed)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}."))
    user_mode(tmp, directory=True)
    try:
        write(tmp)
        if keep_previous:
            prev = target.with_name(f"{target.name}.prev")
            shutil.rmtree(prev, ignore_errors=True)
            if target.exists():
                os.replace(target, prev)
            os.replace(tmp, target)
        else:
            old = target.with_name(f".{target.name}.old")
            if target.exists():
                os.replace(target, old)
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def save_policy(folder: Path, model, vn, config: dict, extra: dict | None = None) -> None:
    """A policy folder (:mod:`agents.controllers.learned`), atomically."""

    def write(tmp: Path) -> None:
        write_policy_folder(tmp, model.policy, config.get("algo", "ppo"), config.get("hyperparams", {}).get(
            "policy", "MlpPolicy"), policy_kwargs_data(config.get("policy_kwargs")), normalization_dict(vn),
            {**config, **(extra or {})})

    atomic_dir(folder, write)


def save_checkpoint(folder: Path, config: dict, snap: dict) -> None:
    """The checkpoint of a snapshot (module docstring), replacing the newest generation and
    keeping it as the previous one."""
    import torch
    from safetensors.torch import save_file

    def write(tmp: Path) -> None:
        save_file({k: v.detach().cpu().contiguous() for k, v in snap["policy"].items()}, str(tmp / FILES[0]))
        user_mode(tmp / FILES[0])  # safetensors writes 0600; every file of a run has the user's mode
        torch.save(snap["optimizer"], tmp / FILES[1])
        meta, arrays = encode(snap)
        np.savez(tmp / FILES[2], **arrays)
        (tmp / FILES[3]).write_text(json.dumps(meta))
        (tmp / FILES[4]).write_text(json.dumps(config, indent=2, default=str))
        (tmp / "manifest.json").write_text(json.dumps({f: _sha256(tmp / f) for f in FILES}, indent=1))

    atomic_dir(folder, write, keep_previous=True)


def _read_generation(folder: Path) -> tuple[dict, dict]:
    """(snapshot, config) of one checkpoint folder; a missing, damaged or altered file raises
    FlutterInputError naming it."""
    import torch
    from safetensors.torch import load_file

    def damaged(name: str, why: str) -> FlutterInputError:
        return FlutterInputError(f"checkpoint file {folder / name} is damaged ({why})")

    check_inside(folder.parent, folder.name)
    check_inside(folder, *FILES, "manifest.json")

    try:
        manifest = json.loads((folder / "manifest.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise damaged("manifest.json", f"{type(exc).__name__}: {exc}") from None
    for f in FILES:
        p = folder / f
        if not p.is_file():
            raise damaged(f, "missing")
        if manifest.get(f) != _sha256(p):
            raise damaged(f, "its SHA-256 differs from the manifest")
    try:
        policy = load_file(str(folder / FILES[0]))
        optimizer = torch.load(folder / FILES[1], map_location="cpu", weights_only=True)
        with np.load(folder / FILES[2], allow_pickle=False) as arrays:
            snap = decode(json.loads((folder / FILES[3]).read_text()), arrays, policy, optimizer)
        config = json.loads((folder / FILES[4]).read_text())
    except Exception as exc:  # noqa: BLE001 - any parse failure is damage, reported by folder
        raise FlutterInputError(f"checkpoint {folder} is damaged ({type(exc).__name__}: {exc})") from None
    return snap, config


def has_checkpoint(run: Path) -> bool:
    return any((run / d / "manifest.json").is_file() for d in ("checkpoint", "checkpoint.prev"))


def load_checkpoint(run: Path) -> tuple[dict, dict]:
    """(snapshot, config) of a run's newest intact checkpoint generation (module docstring)."""
    errors = []
    for d in ("checkpoint", "checkpoint.prev"):
        folder = run / d
        if not folder.exists():
            continue
        try:
            out = _read_generation(folder)
        except FlutterInputError as exc:
            errors.append(str(exc))
            continue
        if errors:
            print(f"warning: {errors[0]}; resuming from the previous generation {folder}", file=sys.stderr)
        return out
    if errors:
        raise FlutterInputError("; ".join(errors) + "; no intact checkpoint to resume from")
    raise FlutterInputError(f"--resume {run}: no checkpoint in that folder (checkpoint/ or checkpoint.prev/)")
