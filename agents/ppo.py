"""PPO training on the batched twin, checkpoints that resume exactly, and learned policies.

``train`` runs stable-baselines3's PPO on :class:`flutter_env.envs.sb3.FlutterVecEnv` wrapped
in ``VecMonitor`` and ``VecNormalize``, with the hyperparameters of
``agents/hyperparams/ppo.yml`` (rl-baselines3-zoo format).  A run folder holds

    config.json            the resolved hyperparameters, environment arguments, seed, command
    checkpoint/            model.zip, normalization.json, state.pkl: the whole training state
                           at the start of a rollout (written atomically)
    best/, final/          model.zip + normalization.json (best by the periodic evaluation)
    evaluations.jsonl      one line per evaluation (at the design condition, fixed seeds):
                           survival rate, rms δ and δ̇ per unit gust
    tensorboard/           when tensorboard is installed

Resuming.  A checkpoint is taken at a rollout boundary and holds everything the next
rollout depends on: policy and optimiser state, the environment copies' states and random
generators, the last observations, VecNormalize's running statistics and discounted
returns, VecMonitor's counters, torch's random state and numpy's global one (PPO shuffles
its minibatches with it).  ``--resume`` therefore continues
bit for bit as the uninterrupted run would (tested); what stable-baselines3 does not allow
is resuming from the middle of a rollout, so Ctrl-C writes the last boundary's snapshot and
the steps collected after it are run again.
"""

from __future__ import annotations

import copy
import json
import math
import os
import pickle
import random
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from flutter_env import ENV_ID
from flutter_env._validate import FlutterInputError

HYPERPARAMS = Path(__file__).parent / "hyperparams" / "ppo.yml"
_CONDITION_KWARGS = ("mach", "qbar_ratio", "qbar", "gust_intensity", "initial_tip")
_ZOO_ONLY = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "frame_stack", "callback", "policy_kwargs",
             "vec_env_wrapper", "env_kwargs")


def _command() -> str:
    """The command line that started this process, with the console script by name."""
    argv = list(sys.argv)
    if argv and Path(argv[0]).name == "flutter-bench":
        argv[0] = "flutter-bench"
    return " ".join(argv)


def _schedule(value: Any):
    """rl-zoo's ``lin_X`` learning-rate schedules, else a constant."""
    if isinstance(value, str) and value.startswith("lin_"):
        v0 = float(value[4:])

        def linear(progress_remaining: float) -> float:
            return progress_remaining * v0

        return linear
    return float(value)


def load_hyperparams(path: str | Path | None = None, env_id: str = ENV_ID) -> dict:
    """The hyperparameter entry of ``env_id`` in an rl-zoo YAML file, parsed: ``policy_kwargs``
    evaluated (``dict`` and ``nn`` only), ``normalize`` a dict, schedules resolved."""
    import yaml

    p = Path(path) if path is not None else HYPERPARAMS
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


# -- learned policies ------------------------------------------------------------------

class LearnedPolicy:
    """A trained PPO policy with its frozen observation normalisation.

    ``predict(obs)`` normalises (o - μ)/√(σ² + ε), clipped to ±clip, and returns the
    deterministic action (the Gaussian's mean, clipped to [-1, 1]); ``mean_action(obs)``
    is the same map in torch, for Jacobians."""

    def __init__(self, model, mean: np.ndarray, var: np.ndarray, epsilon: float, clip_obs: float,
                 config: dict, path: Path | None = None):
        self.model = model
        self.obs_mean = np.asarray(mean, dtype=np.float64)
        self.obs_var = np.asarray(var, dtype=np.float64)
        self.epsilon = float(epsilon)
        self.clip_obs = float(clip_obs)
        self.config = config
        self.path = path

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


def _normalization_dict(vn) -> dict:
    return {"mean": vn.obs_rms.mean.tolist(), "var": vn.obs_rms.var.tolist(), "epsilon": vn.epsilon,
            "clip_obs": vn.clip_obs}


def load_learned(path: str | Path) -> LearnedPolicy:
    """A policy from a folder holding model.zip and normalization.json (a run's best/ or
    final/, a shipped policy), or from a run folder (its best/, else final/)."""
    from stable_baselines3 import PPO

    p = Path(path)
    if p.is_dir() and not (p / "model.zip").is_file():
        for sub in ("best", "final"):
            if (p / sub / "model.zip").is_file():
                p = p / sub
                break
    if not (p / "model.zip").is_file():
        raise FlutterInputError(f"no policy at {path}: expected model.zip and normalization.json")
    norm = json.loads((p / "normalization.json").read_text())
    cfg_path = p / "config.json" if (p / "config.json").is_file() else p.parent / "config.json"
    config = json.loads(cfg_path.read_text()) if cfg_path.is_file() else {}
    model = PPO.load(p / "model.zip", device="cpu")
    return LearnedPolicy(model, norm["mean"], norm["var"], norm["epsilon"], norm["clip_obs"], config, p)


# -- training state snapshots -----------------------------------------------------------

def _core_state(core) -> dict:
    return {"v": core._v.copy(), "delta": core.delta.copy(), "delta_rate": core.delta_rate.copy(),
            "w_white": core.w_white.copy(), "steps": core.steps.copy(), "ptr": core._ptr.copy(),
            "blocks": core._blocks.copy(), "rngs": [copy.deepcopy(r.bit_generator.state) for r in core.rngs],
            "conditions": [c.key for c in core.cond]}


def _restore_core(core, st: dict) -> None:
    from gymnasium.utils import seeding

    for i, key in enumerate(st["conditions"]):
        rng = seeding.np_random(0)[0]
        core.reset_one(i, rng)
        core.set_condition(i, core.condition(*key))
        rng.bit_generator.state = st["rngs"][i]
        core.rngs[i] = rng
    core._v[:] = st["v"]
    core.delta[:] = st["delta"]
    core.delta_rate[:] = st["delta_rate"]
    core.w_white[:] = st["w_white"]
    core.steps[:] = st["steps"]
    core._ptr[:] = st["ptr"]
    core._blocks[:] = st["blocks"]
    core._sync = bool(np.all(core._ptr == core._ptr[0]))


def _snapshot(model, vn, mon, base) -> dict:
    import torch

    return {"policy": copy.deepcopy(model.policy.state_dict()),
            "optimizer": copy.deepcopy(model.policy.optimizer.state_dict()),
            "num_timesteps": model.num_timesteps, "n_updates": model._n_updates,
            "last_obs": np.copy(model._last_obs),
            "last_original_obs": None if model._last_original_obs is None else np.copy(model._last_original_obs),
            "last_episode_starts": np.copy(model._last_episode_starts),
            "ep_info_buffer": list(model.ep_info_buffer), "torch_rng": torch.get_rng_state(),
            # PPO shuffles its minibatches with numpy's global generator
            "numpy_rng": np.random.get_state(), "python_rng": random.getstate(),
            "vecnormalize": {"obs_rms": copy.deepcopy(vn.obs_rms), "ret_rms": copy.deepcopy(vn.ret_rms),
                             "returns": vn.returns.copy(), "old_obs": np.copy(vn.old_obs),
                             "old_reward": np.copy(vn.old_reward)},
            "monitor": {"episode_returns": mon.episode_returns.copy(), "episode_lengths": mon.episode_lengths.copy(),
                        "episode_count": mon.episode_count},
            "batch": {"clipped_actions": base.clipped_actions.copy(), "episode_returns": base.episode_returns.copy()},
            "core": _core_state(base.core)}


def _apply_snapshot(model, vn, mon, base, snap: dict, with_model: bool = True) -> None:
    import torch

    if with_model:
        model.policy.load_state_dict(snap["policy"])
        model.policy.optimizer.load_state_dict(snap["optimizer"])
        model.num_timesteps = snap["num_timesteps"]
        model._n_updates = snap["n_updates"]
    _restore_core(base.core, snap["core"])
    base.clipped_actions[:] = snap["batch"]["clipped_actions"]
    base.episode_returns[:] = snap["batch"]["episode_returns"]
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


def _atomic_dir(target: Path, write) -> None:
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


def _save_policy(folder: Path, model, vn, config: dict, extra: dict | None = None) -> None:
    def write(tmp: Path) -> None:
        model.save(tmp / "model.zip")
        (tmp / "normalization.json").write_text(json.dumps(_normalization_dict(vn)))
        (tmp / "config.json").write_text(json.dumps({**config, **(extra or {})}, indent=2, default=str))

    _atomic_dir(folder, write)


def _save_checkpoint(folder: Path, model, vn, config: dict, snap: dict) -> None:
    def write(tmp: Path) -> None:
        live = _snapshot_of_model(model)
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

    _atomic_dir(folder, write)


def _snapshot_of_model(model):
    return copy.deepcopy(model.policy.state_dict()), copy.deepcopy(model.policy.optimizer.state_dict())


# -- evaluation during training -----------------------------------------------------------

def evaluate_policy(policy, env_kwargs: dict, episodes: int = 8, duration: float = 10.0, seed: int = 10_000) -> dict:
    """Survival and rms δ, δ̇ per unit gust over fixed seeds (common random numbers)."""
    from benchmarks.metrics import run_episodes

    return run_episodes(lambda venv: policy, env_kwargs, episodes, duration, seed)


def _score(ev: dict) -> tuple:
    """Best model: highest survival, then lowest rms δ."""
    rms = ev["td_rms_delta_deg_per_mps"]
    return (ev["survival_rate"], -(rms if rms is not None else math.inf))


# -- training ---------------------------------------------------------------------------

def train(obs: str = "partial", timesteps: int | None = None, seed: int = 0, n_envs: int | None = None,
          config: str | Path | None = None, out: str | Path = "runs/ppo", resume: str | Path | None = None,
          env_kwargs: dict | None = None, eval_every: int = 200_000, eval_episodes: int = 8,
          eval_duration: float = 10.0, checkpoint_every: int = 200_000, progress: bool = True,
          _stop_at: int | None = None) -> dict:
    """Train PPO (module docstring).  Returns a summary dict (also written to summary.json).

    ``resume``: a run folder with a checkpoint; the run continues to the total ``timesteps``
    recorded in its config (or the one given).  ``_stop_at`` (tests) stops after the first
    checkpoint at or beyond that many steps, as an interruption would."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from flutter_env.envs.sb3 import FlutterVecEnv

    out = Path(out)
    started = time.time()
    if resume is not None:
        rdir = Path(resume)
        if not (rdir / "checkpoint" / "state.pkl").is_file():
            raise FlutterInputError(f"--resume {resume}: no checkpoint/state.pkl in that folder")
        cfg = json.loads((rdir / "config.json").read_text())
        out = rdir
        if timesteps is not None:
            cfg["timesteps"] = int(timesteps)
    else:
        hp = load_hyperparams(config)
        kw = {"observation": obs, **(env_kwargs or {})}
        cfg = {"env_id": ENV_ID, "obs": obs, "seed": int(seed), "n_envs": int(n_envs or hp["n_envs"]),
               "timesteps": int(timesteps if timesteps is not None else hp["n_timesteps"]),
               "hyperparams": {k: v for k, v in hp.items() if k not in ("policy_kwargs",)},
               "policy_kwargs": repr(hp["policy_kwargs"]), "env_kwargs": kw,
               "config_file": None if config is None else str(config), "command": _command(),
               "eval": {"every": eval_every, "episodes": eval_episodes, "duration_s": eval_duration}}
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(cfg, indent=2, default=str))
    hp = load_hyperparams(cfg["config_file"])
    algo_kw = {k: v for k, v in hp.items() if k not in _ZOO_ONLY}
    algo_kw["learning_rate"] = _schedule(algo_kw.get("learning_rate", 3e-4))
    if "clip_range" in algo_kw:
        algo_kw["clip_range"] = _schedule(algo_kw["clip_range"])
    torch.set_num_threads(1)
    env_kw = dict(cfg["env_kwargs"])
    for k, v in list(env_kw.items()):
        if isinstance(v, list) and len(v) == 2 and k in ("qbar_ratio", "mach"):
            env_kw[k] = tuple(v)
    base = FlutterVecEnv(cfg["n_envs"], seed=cfg["seed"], **env_kw)
    mon = VecMonitor(base)
    norm = dict(hp["normalize"])
    vn = VecNormalize(mon, gamma=algo_kw.get("gamma", 0.99), **norm)
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tensorboard")
    except ImportError:
        pass
    state = None
    if resume is not None:
        with open(out / "checkpoint" / "state.pkl", "rb") as fh:
            state = pickle.load(fh)
        model = PPO.load(out / "checkpoint" / "model.zip", env=vn, device="cpu", tensorboard_log=tb)
        _apply_snapshot(model, vn, mon, base, state, with_model=False)
    else:
        model = PPO(hp.get("policy", "MlpPolicy"), vn, seed=cfg["seed"], device="cpu", verbose=0,
                    policy_kwargs=hp["policy_kwargs"], tensorboard_log=tb, **algo_kw)
    # evaluate at the design condition (the environment's defaults) on the training environment's
    # definition: randomised or harsher training conditions do not move the yardstick
    eval_kw = {k: v for k, v in env_kw.items() if k not in _CONDITION_KWARGS}
    total = int(cfg["timesteps"])
    evals_path = out / "evaluations.jsonl"
    best_path = out / "best_score.json"
    best = tuple(json.loads(best_path.read_text())["score"]) if best_path.is_file() else None

    class TrainCallback(BaseCallback):
        def __init__(self):
            super().__init__()
            done = model.num_timesteps
            self.next_eval = (done // eval_every + 1) * eval_every if done else eval_every
            self.next_ckpt = (done // checkpoint_every + 1) * checkpoint_every if done else checkpoint_every
            self.snap = None
            self.bar = None

        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=model.num_timesteps, desc=f"PPO {cfg['obs']}", unit="step",
                            disable=not progress, smoothing=0.05)

        def _on_rollout_start(self) -> None:
            nonlocal best
            n = model.num_timesteps
            self.snap = _snapshot(model, vn, mon, base)
            if n >= self.next_ckpt or (_stop_at is not None and n >= _stop_at):
                _save_checkpoint(out / "checkpoint", model, vn, cfg, self.snap)
                self.next_ckpt = (n // checkpoint_every + 1) * checkpoint_every
                if _stop_at is not None and n >= _stop_at:
                    raise _Stop()
            if n >= self.next_eval:
                self.next_eval = (n // eval_every + 1) * eval_every
                pol = LearnedPolicy(model, vn.obs_rms.mean.copy(), vn.obs_rms.var.copy(), vn.epsilon, vn.clip_obs,
                                    cfg)
                ev = evaluate_policy(pol, eval_kw, eval_episodes, eval_duration)
                row = {"timesteps": n, "wall_s": time.time() - started, "survival_rate": ev["survival_rate"],
                       "td_rms_delta_deg_per_mps": ev["td_rms_delta_deg_per_mps"],
                       "td_rms_delta_rate_deg_s_per_mps": ev["td_rms_delta_rate_deg_s_per_mps"],
                       "mean_return": ev["mean_return"]}
                with open(evals_path, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
                for k in ("survival_rate", "td_rms_delta_deg_per_mps", "td_rms_delta_rate_deg_s_per_mps"):
                    if row[k] is not None:
                        self.logger.record(f"eval/{k}", row[k])
                if self.bar is not None:
                    self.bar.set_postfix(surv=f"{ev['survival_rate']:.2f}",
                                         rms=f"{(ev['td_rms_delta_deg_per_mps'] or math.nan):.4f}")
                sc = _score(ev)
                if best is None or sc > best:
                    best = sc
                    _save_policy(out / "best", model, vn, cfg, {"evaluation": row})
                    best_path.write_text(json.dumps({"score": list(sc), "evaluation": row}))

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.n = min(model.num_timesteps, total)
                if model.num_timesteps % 4096 < base.num_envs:
                    self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.n = min(model.num_timesteps, total)
                self.bar.close()

    cb = TrainCallback()
    interrupted = False
    try:
        remaining = max(total - model.num_timesteps, 0)
        if remaining:
            model.learn(remaining, callback=cb, reset_num_timesteps=resume is None and model.num_timesteps == 0,
                        tb_log_name="ppo")
    except _Stop:
        interrupted = True
    except KeyboardInterrupt:
        interrupted = True
        if cb.snap is not None:
            _save_checkpoint(out / "checkpoint", model, vn, cfg, cb.snap)
        print(f"\ninterrupted: checkpoint of step {cb.snap['num_timesteps'] if cb.snap else 0} written to "
              f"{out / 'checkpoint'}; continue with --resume {out}", file=sys.stderr)
    summary = {"out": str(out), "timesteps": model.num_timesteps, "target_timesteps": total,
               "interrupted": interrupted, "wall_s_this_session": time.time() - started}
    if not interrupted:
        _save_policy(out / "final", model, vn, cfg)
        if not (out / "best").exists():
            _save_policy(out / "best", model, vn, cfg)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary


class _Stop(Exception):
    """Raised by the callback to stop a run at a checkpoint (tests of resuming)."""
