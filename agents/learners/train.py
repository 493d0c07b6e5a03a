"""Training on the batched twin: ``flutter-bench train``.

The algorithm (:mod:`agents.learners.algorithms`) runs on
:class:`flutter_env.envs.sb3.FlutterVecEnv` wrapped in ``VecMonitor`` and ``VecNormalize``,
with the hyperparameters of its rl-zoo YAML.  A run folder holds

    config.json            every option, resolved (:mod:`agents.learners.run_config`); a
                           resume follows it
    checkpoint/            the whole training state at the start of a rollout, as data
    checkpoint.prev/       the generation before (:mod:`agents.learners.checkpoint`)
    best/, final/          policy folders (best by the periodic evaluation;
                           :mod:`agents.controllers.learned`)
    evaluations.jsonl      one line per evaluation (design condition, fixed seeds)
    tensorboard/           when tensorboard is installed

Resuming.  A checkpoint holds everything the next rollout depends on
(:mod:`agents.learners.checkpoint`), so ``--resume`` continues bit for bit as the
uninterrupted run would (tested); what stable-baselines3 does not allow is resuming from the
middle of a rollout, so Ctrl-C or SIGTERM writes the last boundary's snapshot and the steps
collected after it are run again.  Checkpoints come every ``checkpoint_every`` steps and
every ``checkpoint_seconds`` (60 s) of wall time, whichever is first.  A new run refuses a
non-empty folder unless ``force``.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from agents.controllers.augmented import Augmentation
from agents.controllers.registry import make_controller
from agents.learners.algorithms import get_algorithm
from agents.learners.augment_env import AugmentedVecEnv
from agents.learners.callbacks import (
    Curriculum,
    PeriodicEvaluation,
    ProgressBar,
    SnapshotCallback,
    StopTraining,
    widened_at,
)
from agents.learners.checkpoint import apply_snapshot, load_checkpoint, save_policy
from agents.learners.run_config import (
    CHECKPOINT_EVERY,
    TrainConfig,
    algorithm_kwargs,
    evaluation_kwargs,
    recorded_hyperparams,
)
from agents.learners.threads import compute_threads
from flutter_env._validate import FlutterInputError, check_count
from flutter_env.envs.sb3 import FlutterVecEnv
from flutter_env.envs.view import law_view
from flutter_env.evaluation.distributions import corners_of
from flutter_env.evaluation.protocol import PROTOCOL
from flutter_env.records.files import check_inside, write_record, write_text


class Interrupted(Exception):
    """SIGTERM (a scheduler's stop) during training, turned into an orderly stop."""


@contextlib.contextmanager
def _sigterm_stops():
    """Within the block SIGTERM raises :class:`Interrupted` (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Interrupted()

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _build(cfg: dict, out: Path, snap: dict | None):
    """(model, VecNormalize, VecMonitor, batched twin) of a run configuration, built as a new
    run is and, when resuming, restored from the checkpoint's snapshot (nothing is unpickled:
    the model is rebuilt from the recorded hyperparameters, then its state loaded)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    algo = get_algorithm(cfg.get("algo", "ppo"))
    hp = recorded_hyperparams(cfg)
    algo_kw = algorithm_kwargs(hp)
    base = FlutterVecEnv(cfg["n_envs"], seed=cfg["seed"], **cfg["env_kwargs"])
    aug = Augmentation.from_data(cfg.get("augmentation"))
    inner = AugmentedVecEnv(base, aug, base_laws(aug, base)) if aug.active else base
    mon = VecMonitor(inner)
    vn = VecNormalize(mon, gamma=algo_kw.get("gamma", 0.99), **dict(hp["normalize"]))
    tb = None
    try:
        import tensorboard  # noqa: F401

        tb = str(out / "tensorboard")
    except ImportError:
        pass
    model = algo.load_class()(hp.get("policy", "MlpPolicy"), vn, seed=cfg["seed"], device="cpu", verbose=0,
                              policy_kwargs=hp["policy_kwargs"], tensorboard_log=tb, **algo_kw)
    if snap is not None:
        apply_snapshot(model, vn, mon, base, snap)
    elif aug.residual is not None:
        zero_action_head(model)
    return model, vn, mon, base


def zero_action_head(model) -> None:
    """A new residual run starts where its base law is: the policy's last layer (its mean action)
    set to zero, so that the correction π(f) is 0 until learning moves it (residual policy
    learning's initialisation); an actor's target network copied after it."""
    import torch

    pol = model.policy
    head = getattr(pol, "action_net", None)
    if head is None:  # SAC, TD3: the actor's mean, or the last linear layer of its Sequential
        mu = pol.actor.mu
        head = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()
    if getattr(pol, "actor_target", None) is not None:
        pol.actor_target.load_state_dict(pol.actor.state_dict())


def base_laws(aug: Augmentation, env) -> dict | None:
    """A residual's base law designed at each corner of ``env``'s Mach distribution and bound to
    ``env``, {Mach: law} (None without a residual; :mod:`agents.learners.augment_env`)."""
    if aug.residual is None:
        return None
    view = law_view(env)
    return {float(m): make_controller(aug.residual, view.wing, float(m)).for_env(view)
            for m in sorted(set(corners_of(view.config.mach)))}


def _finished_steps(out: Path) -> int | None:
    """The steps of a finished run in ``out`` (its summary.json), None otherwise."""
    try:
        summary = json.loads((out / "summary.json").read_text())
        return None if summary.get("interrupted") else int(summary["timesteps"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


#: what a run folder holds: ``--force`` replaces only such a folder
RUN_ENTRIES = frozenset({"config.json", "checkpoint", "checkpoint.prev", "best", "best_score.json", "final",
                         "evaluations.jsonl", "summary.json", "tensorboard"})


def _is_run(out: Path) -> bool:
    """Whether ``out`` is a training run's folder, whole or cut short: nothing but a run's entries
    (:data:`RUN_ENTRIES`, and the hidden temporaries of an interrupted write)."""
    return all(p.name in RUN_ENTRIES or p.name.startswith(".") for p in out.iterdir())


def _prepare_out(out: Path, force: bool) -> None:
    """A new run needs an empty (or absent) folder; ``force`` replaces a run's folder, never
    another (a symbolic link, or a folder holding anything else, is refused)."""
    if out.is_symlink():
        raise FlutterInputError(f"--out {out} is a symbolic link: name the folder itself")
    if out.exists() and not out.is_dir():
        raise FlutterInputError(f"--out {out} is a file, not a folder")
    if not out.exists() and any(p.exists() and not p.is_dir() for p in out.parents):
        raise FlutterInputError(f"--out {out} lies under a file, not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not force:
            done = _finished_steps(out)
            if done is not None:
                raise FlutterInputError(f"--out {out} holds a finished run of {done} steps: pass --force to replace "
                                        f"it, or train it further with --resume {out} --timesteps N (N > {done})")
            raise FlutterInputError(f"--out {out} is not empty: continue it with --resume {out}, or pass --force "
                                    "to replace it")
        if not _is_run(out):
            raise FlutterInputError(f"--out {out} holds files that are not a training run's; --force replaces only a "
                                    "run folder: name a new or empty folder")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def train(options: TrainConfig | None = None, *, out: str | Path = "runs/ppo", resume: str | Path | None = None,
          force: bool = False, progress: bool = True, threads: int | None = 1,
          on_checkpoint: Callable[[int], None] | None = None, on_evaluation: Callable[[dict], None] | None = None,
          _stop_at: int | None = None, **fields: Any) -> dict:
    """Train (module docstring).  Returns a summary dict (also written to summary.json).

    ``options``: a :class:`agents.learners.run_config.TrainConfig`, or its fields by keyword
    (``algo=``, ``obs=``, ``timesteps=`` …), validated once.  ``resume``: a run folder with a
    checkpoint; the run continues with its recorded options (to the total ``timesteps`` given,
    if one is).  ``threads``: torch and BLAS threads for the run (restored afterwards).  ``_stop_at``
    (tests) stops after the first checkpoint at or beyond that many steps, as an interruption
    would.  ``on_checkpoint(step)`` is called after each checkpoint is on disk (the Ray Tune
    backend reports the run folder to Tune there); ``on_evaluation(row)`` after each periodic
    evaluation (a search's pruner: raising :class:`~agents.learners.callbacks.StopTraining`
    there ends the run as interrupted, its checkpoint kept).  A curriculum (``{"qbar_ratio": q,
    "survival": s}``) trains at q̄ ratio q until a periodic evaluation survives a share >= s,
    then on the run's own q̄ distribution (:class:`agents.learners.callbacks.Curriculum`);
    only evaluations after that may make best/."""
    started = time.time()
    snap0 = None
    if resume is not None:
        out, snap0, cfg = _resume(Path(resume), fields.get("timesteps"))
    else:
        out = Path(out)
        cfg = (options if options is not None else TrainConfig(**fields)).run_config()
        _prepare_out(out, force)
        write_text(out / "config.json", json.dumps(cfg, indent=2, default=str))
    with compute_threads(threads):
        summary = _learn(cfg, out, snap0, started, progress, on_checkpoint, _stop_at, fresh=snap0 is None,
                         on_evaluation=on_evaluation)
    write_record(out / "summary.json", summary, indent=2)
    return summary


def _resume(out: Path, timesteps: int | None) -> tuple[Path, dict, dict]:
    """(folder, snapshot, recorded config) of a run to continue (its links checked)."""
    check_inside(out, "config.json", "evaluations.jsonl", "best_score.json", "summary.json", "best", "final",
                 "checkpoint", "checkpoint.prev", written=True)
    if not (out / "config.json").is_file():
        raise FlutterInputError(f"--resume {out}: no config.json in that folder (not a run folder)")
    if _killed_before_first_checkpoint(out):  # nothing learned was kept: the recorded run from its start
        print(f"note: {out} holds no checkpoint yet (stopped before the first); starting it from step 0",
              file=sys.stderr)
        snap0, cfg = None, json.loads((out / "config.json").read_text())
        if not isinstance(cfg, dict):
            raise FlutterInputError(f"--resume {out}: config.json is not a JSON object")
    else:
        snap0, cfg = load_checkpoint(out)
    try:  # the recorded options, validated as a new run's are (a damaged value is one line, not a traceback)
        TrainConfig.from_run_config(cfg)
    except FlutterInputError as exc:
        raise FlutterInputError(f"{out}: the recorded options (checkpoint/config.json): {exc}") from None
    if timesteps is not None:
        cfg["timesteps"] = check_count("timesteps", timesteps)
        done = max(int(snap0["num_timesteps"]) if snap0 is not None else 0, _finished_steps(out) or 0)
        if cfg["timesteps"] < done:
            raise FlutterInputError(f"--timesteps {cfg['timesteps']} is below the step {done} {out} has reached: "
                                    f"a resumed run only goes on (valid range [{done}, inf))")
    return out, snap0, cfg


def _killed_before_first_checkpoint(out: Path) -> bool:
    """A run folder with its config.json and nothing else a run writes (no checkpoint generation,
    no evaluation row, no best/ or final/, no summary)."""
    if any((out / d).exists() for d in ("checkpoint", "checkpoint.prev", "best", "final", "summary.json")):
        return False
    ev = out / "evaluations.jsonl"
    return not ev.exists() or not ev.read_text().strip()


def _learn(cfg: dict, out: Path, snap0, started: float, progress: bool, on_checkpoint, _stop_at,
           fresh: bool, on_evaluation=None) -> dict:
    """Build the model (from ``snap0`` where resuming), learn to the recorded total with the
    checkpoint, evaluation (and curriculum) callbacks, and end as the module docstring says."""
    from stable_baselines3.common.callbacks import CallbackList

    model, vn, mon, base = _build(cfg, out, snap0)
    total = int(cfg["timesteps"])
    ev = cfg["eval"]
    bar = ProgressBar(total, f"{cfg.get('algo', 'ppo').upper()} {cfg['obs']}", progress)
    snap = SnapshotCallback(out / "checkpoint", vn, mon, base, cfg, cfg.get("checkpoint_every", CHECKPOINT_EVERY),
                            _stop_at, cfg.get("checkpoint_seconds", 60.0), on_checkpoint)
    cur = cfg.get("curriculum")
    evaluation = PeriodicEvaluation(out, vn, cfg, evaluation_kwargs(cfg["env_kwargs"]), ev["every"],
                                    ev["episodes"], ev["duration_s"], PROTOCOL.training_eval_seed, started, bar,
                                    on_evaluation=on_evaluation)
    callbacks = [snap, evaluation]
    if cur is not None:
        wide = {"mach": base.core.config.mach, "qbar_ratio": base.core.config.qbar_ratio}
        stage = Curriculum(base, cur, wide, evaluation, widened_at(out, cur, model.num_timesteps))
        evaluation.eligible = lambda: stage.widened
        callbacks.append(stage)
    interrupted = signal_name = None
    remaining = max(total - model.num_timesteps, 0)
    try:
        if remaining:
            with _sigterm_stops():
                model.learn(remaining, callback=CallbackList([*callbacks, bar]),
                            reset_num_timesteps=fresh and model.num_timesteps == 0, tb_log_name=cfg.get("algo", "ppo"))
    except StopTraining:
        interrupted = True
    except (KeyboardInterrupt, Interrupted) as exc:
        interrupted = True
        signal_name = "SIGTERM" if isinstance(exc, Interrupted) else "SIGINT"
        snap.save()
        step = snap.snap["num_timesteps"] if snap.snap else 0
        print(f"\ninterrupted ({signal_name}): checkpoint of step {step} in {out / 'checkpoint'}; continue "
              f"with --resume {out}", file=sys.stderr)
    summary = {"out": str(out), "timesteps": model.num_timesteps, "target_timesteps": total,
               "interrupted": bool(interrupted), "signal": signal_name, "wall_s_this_session": time.time() - started}
    if cur is not None:
        summary["curriculum_widened_at"] = stage.at
    if not interrupted:
        if remaining:
            evaluation.finish()
            snap.save()  # a finished run resumes with a larger --timesteps
        save_policy(out / "final", model, vn, cfg)
    return summary
