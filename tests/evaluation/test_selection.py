"""Checkpoint selection against the final weights (benchmarks.studies.selection).

Reference: a second method inside the project — each policy's survival on the task's records is
the task scorer's (benchmarks.studies.task_scores.score) run on the same folder and seeds, and the
McNemar counts are the paired outcomes' own."""

import numpy as np
import pytest

from agents.controllers.registry import make_controller
from agents.learners.train import train
from benchmarks.studies.selection import report, run
from benchmarks.studies.task_scores import score
from flutter_env._validate import FlutterInputError
from flutter_env.tasks import task
from flutter_env.wings import get_wing

TINY = """
FlutterSuppression-v0:
  n_envs: 4
  n_timesteps: 2048
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 256
  n_epochs: 2
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[16, 16], log_std_init=-1.5)"
"""


def test_selection_scores_best_and_final_on_the_same_records(tmp_path):
    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY)
    train(out=tmp_path / "r", obs="partial", seed=1, config=cfg, eval_every=1024, eval_episodes=2, eval_duration=0.4,
          env_kwargs=task("FlutterSection-v0").kwargs, progress=False)
    res = run([tmp_path / "r"], "FlutterSection-v0", episodes=6, seed=100_000)
    row = res["rows"][0]
    law = make_controller(f"ppo:{tmp_path / 'r' / 'final'}", get_wing("typical-section-flap"), 0.2)
    direct = score(law, "FlutterSection-v0", "partial", 6, 100_000)
    assert row["final"]["survival_rate"] == direct["survival_rate"]
    m = row["mcnemar"]
    assert m["episodes"] == 6 and m["only_a"] + m["only_b"] + m["both"] + m["neither"] == 6
    assert np.isclose(m["difference"], row["best"]["survival_rate"] - row["final"]["survival_rate"])
    assert row["verdict"] in ("chosen better", "final better", "tie")
    # at another horizon: the same scoring at that length (task_scores.score's duration)
    res = run([tmp_path / "r"], "FlutterSection-v0", episodes=4, seed=100_000, duration=2.0)
    direct = score(law, "FlutterSection-v0", "partial", 4, 100_000, duration=2.0)
    assert res["records"]["duration_s"] == 2.0 and res["rows"][0]["final"]["survival_rate"] == direct["survival_rate"]
    assert "but for its 2-s episodes" in report(res)
    with pytest.raises(FlutterInputError, match="duration"):
        run([tmp_path / "r"], "FlutterSection-v0", episodes=2, seed=100_000, duration=0.0)


def test_selection_refuses_a_folder_that_is_not_a_finished_run(tmp_path):
    with pytest.raises(FlutterInputError, match="no best/policy.safetensors"):
        run([tmp_path], "FlutterSection-v0", episodes=2, seed=100_000)


def test_a_policy_on_another_wings_observation_is_refused_when_bound(tmp_path):
    """A policy trained on the section's 6-entry observation, bound to the paper wing's 12: one
    line naming both, before any episode (it used to fail inside the first forward pass)."""
    from flutter_env.envs.core import FlutterCore
    from flutter_env.evaluation.engine import bind_policy

    law = make_controller("ppo-section", get_wing("typical-section-flap"), 0.2)
    with pytest.raises(FlutterInputError, match="reads 6 observation entries.*this environment gives 12"):
        bind_policy(law, FlutterCore(1, observation="partial"))
