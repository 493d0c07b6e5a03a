"""Training on the batched twin: ``flutter-bench train``.

The algorithm (:mod:`agents.learners.algorithms`) runs on
:class:`flutter_env.envs.sb3.FlutterVecEnv` wrapped in ``VecMonitor`` and ``VecNormalize``,
with the hyperparameters of its rl-zoo YAML.  A run folder holds

    config.json            the resolved configuration (:mod:`agents.learners.run_config`)
    checkpoint/            model.zip, normalization.json, state.pkl: the whole training state
                           at the start of a rollout (written atomically)
    best/, final/          policy folders (best by the periodic evaluation)
    evaluations.jsonl      one line per evaluation (design condition, fixed seeds)
    tensorboard/           when tensorboard is installed

Resuming.  A checkpoint holds everything the next rollout depends on
(:mod:`agents.learners.checkpoint`), so ``--resume`` continues bit for bit as the
uninterrupted run would (tested); what stable-baselines3 does not allow is resuming from the
middle of a rollout, so Ctrl-C writes the last boundary's snapshot and the steps collected
after it are run again.
"""

from __future__ import annotations

import contextlib
import json
import sys
import time
from pathlib import Path

from agents.learners.algorithms import get_algorithm
from agents.learners.callbacks import PeriodicEvaluation, ProgressBar, SnapshotCallback, StopTraining
from agents.learners.checkpoint import apply_snapshot, load_state, save_policy
from agents.learners.run_config import algorithm_kwargs, evaluation_kwargs, load_hyperparams, new_run_config
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation import PROTOCOL


@contextlib.contextmanager
def torch_threads(n: int | None):
    """Run a block with torch using ``n`` threads (None: unchanged), restored afterwards."""
    import torch

    if n is None:
        yield
        return
    old = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(old)


def _resume_config(resume: str | Path, timesteps: int | None) -> dict:
    rdir = Path(resume)
    if not (rdir / "checkpoint" / "state.pkl").is_file():
        raise FlutterInputError(f"--resume {resume}: no checkpoint/state.pkl in that folder")
    cfg = json.loads((rdir / "config.json").read_text())
    if timesteps is not None:
        cfg["timesteps"] = int(timesteps)
    return cfg


def _build(cfg: dict, out: Path, resume: bool):
    """(model, VecNormalize, VecMonitor, batched twin) of a run configuration, restored from
    the checkpoint when resuming."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from flutter_env.envs.sb3 import FlutterVecEnv

    algo = get_algorithm(cfg.get("algo", "ppo"))
    hp = load_hyperparams(cfg["config_file"], algo=algo.name)
    algo_kw = algorithm_kwargs(hp)
    base = FlutterVecEnv(cfg["n_envs"], seed=cfg["seed"], **cfg["env_kwargs"])
    mon = VecMonitor(base)
    vn = VecNormalize(mon, gamma=algo_kw.get("gamma", 0.99), **dict(hp["normalize"]))
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tensorboard")
    except ImportError:
        pass
    cls = algo.load_class()
    if resume:
        state = load_state(out / "checkpoint")
        model = cls.load(out / "checkpoint" / "model.zip", env=vn, device="cpu", tensorboard_log=tb)
        apply_snapshot(model, vn, mon, base, state, with_model=False)
    else:
        model = cls(hp.get("policy", "MlpPolicy"), vn, seed=cfg["seed"], device="cpu", verbose=0,
                    policy_kwargs=hp["policy_kwargs"], tensorboard_log=tb, **algo_kw)
    return model, vn, mon, base


def train(obs: str = "partial", timesteps: int | None = None, seed: int = 0, n_envs: int | None = None,
          config: str | Path | None = None, out: str | Path = "runs/ppo", resume: str | Path | None = None,
          env_kwargs: dict | None = None, eval_every: int = 200_000,
          eval_episodes: int = PROTOCOL.training_eval_episodes,
          eval_duration: float = PROTOCOL.training_eval_duration_s, checkpoint_every: int = 200_000,
          progress: bool = True, algo: str = "ppo", threads: int | None = 1, _stop_at: int | None = None) -> dict:
    """Train (module docstring).  Returns a summary dict (also written to summary.json).

    ``resume``: a run folder with a checkpoint; the run continues to the total ``timesteps``
    recorded in its config (or the one given), with its recorded evaluation and checkpoint
    settings.  ``threads``: torch threads for the run (restored afterwards).  ``_stop_at``
    (tests) stops after the first checkpoint at or beyond that many steps, as an interruption
    would."""
    from stable_baselines3.common.callbacks import CallbackList

    started = time.time()
    if resume is not None:
        out = Path(resume)
        cfg = _resume_config(resume, timesteps)
    else:
        out = Path(out)
        cfg = new_run_config(algo, obs, timesteps, seed, n_envs, config, env_kwargs, eval_every, eval_episodes,
                             eval_duration, checkpoint_every)
        out.mkdir(parents=True, exist_ok=True)
        (out / "config.json").write_text(json.dumps(cfg, indent=2, default=str))
    with torch_threads(threads):
        model, vn, mon, base = _build(cfg, out, resume is not None)
        total = int(cfg["timesteps"])
        ev = cfg["eval"]
        bar = ProgressBar(total, f"{cfg.get('algo', 'ppo').upper()} {cfg['obs']}", progress)
        snap = SnapshotCallback(out / "checkpoint", vn, mon, base, cfg, cfg.get("checkpoint_every", checkpoint_every),
                                _stop_at)
        evaluation = PeriodicEvaluation(out, vn, cfg, evaluation_kwargs(cfg["env_kwargs"]), ev["every"],
                                        ev["episodes"], ev["duration_s"], PROTOCOL.training_eval_seed, started, bar)
        interrupted = False
        try:
            remaining = max(total - model.num_timesteps, 0)
            if remaining:
                model.learn(remaining, callback=CallbackList([snap, evaluation, bar]),
                            reset_num_timesteps=resume is None and model.num_timesteps == 0,
                            tb_log_name=cfg.get("algo", "ppo"))
        except StopTraining:
            interrupted = True
        except KeyboardInterrupt:
            interrupted = True
            snap.save()
            step = snap.snap["num_timesteps"] if snap.snap else 0
            print(f"\ninterrupted: checkpoint of step {step} written to {out / 'checkpoint'}; continue with "
                  f"--resume {out}", file=sys.stderr)
        summary = {"out": str(out), "timesteps": model.num_timesteps, "target_timesteps": total,
                   "interrupted": interrupted, "wall_s_this_session": time.time() - started}
        if not interrupted:
            save_policy(out / "final", model, vn, cfg)
            if not (out / "best").exists():
                save_policy(out / "best", model, vn, cfg)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
