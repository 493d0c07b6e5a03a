"""Reference scores of the tasks (benchmarks.studies.task_scores)."""

import pytest

from agents.controllers.registry import make_controller
from benchmarks.studies.task_scores import RandomLaw, score, task_scores
from flutter_env.evaluation.runs import run_episodes
from flutter_env.wings import NEWSOM


def test_task_score_is_the_engines_cell():
    # Reference: the evaluation engine's cell on the same records (a second method): the same
    # survivors, the same rms δ and the same return, to rounding
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    a = score(law, "FlutterPaperWing-v0", "partial", episodes=6, seed=100000)
    b = run_episodes(law, {"mach": 0.9, "qbar_ratio": 1.5}, episodes=6, duration=10.0, seed=100000)
    assert a["survival_rate"] == b["survival_rate"]
    assert a["rms_delta_deg_per_mps"] == pytest.approx(b["td_rms_delta_deg_per_mps"], rel=1e-12)
    assert a["mean_return"] == pytest.approx(b["mean_return"], rel=1e-12)


def test_easy_task_separates_open_loop_from_lqr():
    # Reference: above its flutter q̄ the open-loop section diverges (an unstable pair), the
    # partial-state LQR law stabilises it; sensors laws do not apply to a section
    res = task_scores("FlutterSection-v0", laws=("random", "open-loop", "lqr-partial", "lqg-gust"), episodes=6)
    rows = res["laws"]
    assert rows["open-loop"]["survival_rate"] == 0.0 and rows["random"]["survival_rate"] == 0.0
    assert rows["lqr-partial"]["survival_rate"] == 1.0
    assert "no planform" in rows["lqg-gust"]["not_applicable"]
    assert res["best_classical"] == "lqr-partial"
    assert res["flutter"]["velocity_m_s"] == pytest.approx(64.18, rel=0.01)
    # the one-lag plant against the p-k method on the same tables (docs/model.md's table: -4.0 %)
    f = res["flutter"]
    assert f["fit_qbar_error"] == pytest.approx(f["qbar_pa"] / f["pk_qbar_pa"] - 1) == pytest.approx(-0.040, abs=0.002)


def test_random_law_is_seeded():
    import numpy as np

    a, b = RandomLaw(3).predict(np.zeros((4, 6)))[0], RandomLaw(3).predict(np.zeros((4, 6)))[0]
    np.testing.assert_array_equal(a, b)
    assert a.shape == (4, 1) and np.all(np.abs(a) <= 1)


def test_task_laws_are_compared_pairwise_on_the_same_records():
    # Reference: the exact McNemar test on the per-episode outcomes both laws ran on the same
    # records (copy i seeded seed + i): the open loop survives none of the episodes the LQR law survives
    from benchmarks.measure.statistics import mcnemar_exact

    res = task_scores("FlutterSection-v0", laws=("open-loop", "lqr-partial"), episodes=6)
    c = res["paired"]["open-loop"]
    ref = res["laws"]["lqr-partial"]["episode_survived"]
    assert res["best_classical"] == "lqr-partial" and c["only_a"] == 0 and c["only_b"] == sum(ref)
    assert c["p_value"] == mcnemar_exact(res["laws"]["open-loop"]["episode_survived"], ref)["p_value"]


def test_a_task_scored_at_another_horizon_is_the_engines_cell_of_that_length(tmp_path):
    # Reference: the engine's cell of the same records at the same length (a second method), as
    # at the registered 10 s; a duration outside (0, 600] s is one line naming it
    from benchmarks.studies.task_scores import run
    from flutter_env._validate import FlutterInputError

    law = make_controller("lqr-partial", NEWSOM, 0.9)
    a = score(law, "FlutterPaperWing-v0", "partial", episodes=4, seed=100000, duration=3.0)
    b = run_episodes(law, {"mach": 0.9, "qbar_ratio": 1.5}, episodes=4, duration=3.0, seed=100000)
    assert a["mean_length_s"] == pytest.approx(3.0) and a["survival_rate"] == b["survival_rate"]
    assert a["rms_delta_deg_per_mps"] == pytest.approx(b["td_rms_delta_deg_per_mps"], rel=1e-12)
    for bad in (0.0, -1.0, 601.0, float("nan")):
        with pytest.raises(FlutterInputError, match="duration"):
            run(["FlutterSection-v0"], episodes=2, out=tmp_path, duration=bad, progress=False)
