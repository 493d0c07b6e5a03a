"""Training callbacks, composed with stable-baselines3's ``CallbackList`` in this order:

1. :class:`SnapshotCallback` — at each rollout start takes the training snapshot
   (:func:`agents.learners.checkpoint.snapshot`) and writes the checkpoint every
   ``every`` steps (``stop_at``: stop after the first checkpoint at or past that step, as an
   interruption would; tests of resuming);
2. :class:`PeriodicEvaluation` — every ``every`` steps evaluates the current policy on fixed
   seeds (:func:`flutter_env.evaluation.runs.run_episodes`), appends a line to
   ``evaluations.jsonl`` and keeps the best policy in ``best/`` (highest survival, then
   lowest rms δ);
3. :class:`Curriculum` — where the run has one, widens the q̄ ratio from its fixed start to
   the run's distribution after the first evaluation that survives enough;
4. :class:`ProgressBar` — a tqdm bar over the run's total steps.

The snapshot is taken before the evaluation, which draws no random numbers of the training
process, so an evaluated run and its resumed twin stay bit for bit alike.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from stable_baselines3.common.callbacks import BaseCallback

from agents.controllers.augmented import augment_law
from agents.controllers.learned import LearnedPolicy
from agents.learners.checkpoint import save_checkpoint, save_policy, snapshot
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.evaluation.runs import run_episodes
from flutter_env.records.files import finite_or_null, write_record, write_text


class StopTraining(Exception):
    """Raised by :class:`SnapshotCallback` to stop a run at a checkpoint (``stop_at``)."""


def _next(done: int, every: int) -> int:
    return (done // every + 1) * every if done else every


class SnapshotCallback(BaseCallback):
    """Snapshot at every rollout start; checkpoint every ``every`` steps and every ``seconds``
    of wall time (at the next rollout boundary), so that an interruption loses at most that
    much work."""

    def __init__(self, folder: Path, vn, mon, base, config: dict, every: int, stop_at: int | None = None,
                 seconds: float | None = None, on_checkpoint=None):
        super().__init__()
        self.on_checkpoint = on_checkpoint
        self.folder, self.vn, self.mon, self.base, self.config = folder, vn, mon, base, config
        self.every = int(every)
        self.seconds = seconds
        self.stop_at = stop_at
        self.snap: dict | None = None
        self.saved_step: int | None = None
        self.next_ckpt: int | None = None
        self.last_save = time.monotonic()

    def _on_training_start(self) -> None:
        self.next_ckpt = _next(self.model.num_timesteps, self.every)
        self.last_save = time.monotonic()
        self.rng_before_noise = None
        if getattr(self.model, "use_sde", False):  # gSDE draws its matrix just before the rollout starts
            import torch

            policy = self.model.policy
            draw = policy.reset_noise

            def reset_noise(*args, **kwargs):
                self.rng_before_noise = torch.get_rng_state()
                return draw(*args, **kwargs)

            policy.reset_noise = reset_noise

    def _on_rollout_start(self) -> None:
        n = self.model.num_timesteps
        stop = self.stop_at is not None and n >= self.stop_at
        due = self.seconds is not None and time.monotonic() - self.last_save >= self.seconds and n > 0
        # an on-policy rollout is long and its snapshot cheap: take one at every boundary, so an
        # interruption saves the last; an off-policy "rollout" is a step or a few and its
        # snapshot holds the replay buffer: take one only when a checkpoint is due
        from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

        if isinstance(self.model, OnPolicyAlgorithm) or n >= self.next_ckpt or stop or due:
            self.snap = snapshot(self.model, self.vn, self.mon, self.base, self.rng_before_noise)
        if n >= self.next_ckpt or stop or due:
            self.save()
            if n >= self.next_ckpt:
                self.next_ckpt = (n // self.every + 1) * self.every
            if stop:
                raise StopTraining()

    def save(self) -> None:
        """Write the last snapshot as the checkpoint (unless it is already on disk)."""
        if self.snap is not None and self.snap["num_timesteps"] != self.saved_step:
            save_checkpoint(self.folder, self.config, self.snap)
            self.saved_step = self.snap["num_timesteps"]
            self.last_save = time.monotonic()
            if self.on_checkpoint is not None:
                self.on_checkpoint(self.saved_step)

    def _on_step(self) -> bool:
        return True


def read_best(path: Path) -> tuple | None:
    """The best score so far (null entries, from runs that never survived, are -inf)."""
    if not path.is_file():
        return None
    try:
        sc = json.loads(path.read_text())["score"]
        return tuple(-math.inf if s is None else float(s) for s in sc)
    except (ValueError, KeyError, TypeError, UnicodeDecodeError):
        raise FlutterInputError(f"{path} is damaged; delete it to restart the best-policy selection") from None


def time_fraction(ev: dict) -> float:
    """The share of the episodes' time survived: mean over episodes of min(t_fail, T) / T."""
    d = ev["episode_data"]
    T = float(d["duration_s"])
    times = [T if t is None else min(float(t), T) for t in d["failure_time_s"]]
    return sum(times) / (len(times) * T) if times else 0.0


def score(ev: dict) -> tuple:
    """Best model: highest survival, then lowest rms δ, then the longest time survived."""
    rms = ev["td_rms_delta_deg_per_mps"]
    return (ev["survival_rate"], -(rms if rms is not None else math.inf), time_fraction(ev))


class PeriodicEvaluation(BaseCallback):
    def __init__(self, out: Path, vn, config: dict, env_kwargs: dict, every: int, episodes: int, duration: float,
                 seed: int, started: float, progress: "ProgressBar | None" = None, eligible=None,
                 on_evaluation=None):
        super().__init__()
        #: ``on_evaluation(row)``: called after each evaluation's row and best/ are on disk (a
        #: search's pruner; raising :class:`StopTraining` there stops the run)
        self.on_evaluation = on_evaluation
        #: ``eligible()``: whether the current policy may become best/ (a curriculum's
        #: fixed-q̄ stage may not: it has not met the run's own conditions)
        self.eligible = eligible
        self.last: dict | None = None
        self.out, self.vn, self.config, self.env_kwargs = out, vn, config, env_kwargs
        self.every, self.episodes, self.duration, self.seed = int(every), int(episodes), float(duration), int(seed)
        self.started = started
        self.progress = progress
        self.best_path = out / "best_score.json"
        self.best = read_best(self.best_path)
        self.next_eval: int | None = None

    def _on_training_start(self) -> None:
        """Where to evaluate next.  A resume drops the rows an interruption left beyond its
        checkpoint (they are redone, not duplicated) and redoes, first, an evaluation that was
        due by the checkpoint's step but not recorded (an interruption during it): the policy is
        the checkpoint's, so the row, best/ and the curriculum come out as uninterrupted."""
        n = self.model.num_timesteps
        path = self.out / "evaluations.jsonl"
        rows = [json.loads(x) for x in path.read_text().splitlines()] if path.is_file() else []
        kept = [r for r in rows if r["timesteps"] <= n]
        if len(kept) < len(rows):
            print(f"warning: {len(rows) - len(kept)} evaluation(s) after the checkpoint's step {n} were lost with "
                  "their training; they are redone", file=sys.stderr)
            write_text(path, "".join(json.dumps(r) + "\n" for r in kept))
        last = kept[-1]["timesteps"] if kept else 0
        due = (n // self.every) * self.every
        self.next_eval = n if n and due > last else _next(n, self.every)

    def _on_rollout_start(self) -> None:
        n = self.model.num_timesteps
        if n < self.next_eval:
            return
        self.next_eval = (n // self.every + 1) * self.every
        self.evaluate(n)

    def finish(self) -> None:
        """The end of training: evaluate the final policy unless the last evaluation was of it
        (best/ is only ever an evaluated policy)."""
        n = self.model.num_timesteps
        if self.last is None or self.last["timesteps"] != n:
            self.evaluate(n)

    def evaluate(self, n: int) -> None:
        """One evaluation at step ``n``: a row in evaluations.jsonl, best/ if it scores best."""
        vn = self.vn
        pol = LearnedPolicy(self.model.policy, vn.obs_rms.mean.copy(), vn.obs_rms.var.copy(), vn.epsilon, vn.clip_obs,
                            self.config)
        wrapper = vn.venv.venv  # VecNormalize(VecMonitor(AugmentedVecEnv)) where augmented
        aug = getattr(wrapper, "augmentation", None)
        if aug is not None:  # a residual acts on its base designed at the evaluation's Mach
            mach = EnvConfig.from_kwargs(**self.env_kwargs).nominal_mach
            pol = augment_law(pol, aug, wrapper.base_for(mach) if aug.residual is not None else None)
        ev = run_episodes(pol, self.env_kwargs, self.episodes, self.duration, self.seed)
        row = {"timesteps": n, "wall_s": time.time() - self.started, "survival_rate": ev["survival_rate"],
               "td_rms_delta_deg_per_mps": ev["td_rms_delta_deg_per_mps"],
               "td_rms_delta_rate_deg_s_per_mps": ev["td_rms_delta_rate_deg_s_per_mps"],
               "mean_return": ev["mean_return"], "time_fraction": time_fraction(ev)}
        if self.eligible is not None:
            row["stage"] = "wide" if self.eligible() else "fixed"
        with open(self.out / "evaluations.jsonl", "a") as fh:
            fh.write(json.dumps(row) + "\n")
        self.last = row
        for k in ("survival_rate", "td_rms_delta_deg_per_mps", "td_rms_delta_rate_deg_s_per_mps"):
            if row[k] is not None:
                self.logger.record(f"eval/{k}", row[k])
        if self.progress is not None and self.progress.bar is not None:
            self.progress.bar.set_postfix(surv=f"{ev['survival_rate']:.2f}",
                                          rms=f"{(ev['td_rms_delta_deg_per_mps'] or math.nan):.4f}")
        sc = score(ev)
        if (self.eligible is None or self.eligible()) and (self.best is None or sc > self.best):
            self.best = sc
            save_policy(self.out / "best", self.model, vn, self.config, {"evaluation": row})
            write_record(self.best_path, finite_or_null({"score": list(sc), "evaluation": row}), indent=None)
        if self.on_evaluation is not None:
            self.on_evaluation(row)

    def _on_step(self) -> bool:
        return True


def widened_at(out: Path, curriculum: dict, upto: int) -> int | None:
    """The step at which a run's curriculum widened: the first evaluation at or before
    ``upto`` steps (a resume's snapshot) whose survival reached the curriculum's share."""
    path = out / "evaluations.jsonl"
    if not path.is_file():
        return None
    for line in path.read_text().splitlines():
        row = json.loads(line)
        if row["timesteps"] <= upto and row["survival_rate"] >= curriculum["survival"]:
            return int(row["timesteps"])
    return None


class Curriculum(BaseCallback):
    """q̄ ratio fixed at ``curriculum["qbar_ratio"]`` until the first periodic evaluation
    (the design condition) survives a share >= ``curriculum["survival"]`` of its episodes; the
    run's own q̄ distribution from that rollout on (``FlutterCore.redraw``).  Measured
    reason: with q̄ drawn per episode from the start, most samples come from long
    low-q̄ episodes whose divergence lies beyond the discount horizon, and the agents learn
    to command nothing; a law learned at one q̄ keeps and widens its range when the draws
    widen.  The stage is a function of ``evaluations.jsonl``, so a resume rebuilds it."""

    def __init__(self, base, curriculum: dict, wide: dict, evaluation: PeriodicEvaluation, at: int | None):
        super().__init__()
        self.base, self.curriculum, self.wide, self.evaluation = base, curriculum, wide, evaluation
        self.at = at
        if at is None:
            base.core.redraw(qbar_ratio=curriculum["qbar_ratio"])

    @property
    def widened(self) -> bool:
        return self.at is not None

    def _on_rollout_start(self) -> None:
        row = self.evaluation.last
        if self.at is None and row is not None and row["survival_rate"] >= self.curriculum["survival"]:
            self.at = int(row["timesteps"])
            self.base.core.redraw(**self.wide)
            self.logger.record("curriculum/widened_at", self.at)

    def _on_step(self) -> bool:
        return True


class ProgressBar(BaseCallback):
    def __init__(self, total: int, desc: str, enabled: bool = True):
        super().__init__()
        self.total, self.desc, self.enabled = int(total), desc, enabled
        self.bar = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, initial=self.model.num_timesteps, desc=self.desc, unit="step",
                        disable=not self.enabled, smoothing=0.05)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.n = min(self.model.num_timesteps, self.total)
            if self.model.num_timesteps % 4096 < self.training_env.num_envs:
                self.bar.refresh()
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.n = min(self.model.num_timesteps, self.total)
            self.bar.close()
