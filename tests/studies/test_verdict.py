"""The verdict over every test condition (benchmarks.studies.verdict).

References: hand-computed aggregates of small synthetic evaluations (a condition where every
law fails counts 0 for every law; the rms δ score against the best surviving law), the exact
McNemar test for one seed (benchmarks.measure.statistics.mcnemar_exact), Holm's correction, and a
bootstrap of constant data (an interval of zero width at the value).
"""

import numpy as np
import pytest

from benchmarks.measure.statistics import hierarchical_bootstrap, mcnemar_exact, paired_sign_test
from benchmarks.report.verdict import verdict_report
from benchmarks.studies.verdict import ORACLE, aggregate

CONDITIONS = ("a", "b", "dead")


def _ev(*conds):
    """An evaluation from per-condition (survived list, rms list) pairs."""
    rows = []
    for name, (surv, rms) in zip(("a", "b", "dead"), conds):
        rows.append({"condition": name, "survival_rate": float(np.mean(surv)),
                     "episode_data": {"survived": list(surv),
                                      "rms_delta_deg_per_mps": [r if s else None for s, r in zip(surv, rms)]}})
    return {"rows": rows}


DEAD = ([0, 0, 0, 0], [0, 0, 0, 0])
EVALS = {"f-seed0": _ev(([1, 1, 1, 1], [4, 4, 4, 4]), ([1, 1, 0, 0], [6, 6, 0, 0]), DEAD),
         "f-seed1": _ev(([1, 1, 1, 0], [5, 5, 5, 0]), ([1, 1, 1, 1], [6, 6, 6, 6]), DEAD),
         "lqr": _ev(([0, 0, 0, 0], [0, 0, 0, 0]), ([1, 1, 1, 1], [3, 3, 3, 3]), DEAD),
         "lqr" + ORACLE: _ev(([1, 1, 1, 1], [8, 8, 8, 8]), ([1, 1, 1, 1], [2, 2, 2, 2]), DEAD)}


@pytest.fixture(scope="module")
def agg():
    return aggregate(EVALS, {"f": ["f-seed0", "f-seed1"]}, ["lqr"], CONDITIONS, n_resamples=300)


def test_every_condition_counts_and_a_dead_one_is_zero_for_all(agg):
    f = agg["laws"]["f"]
    # seed × condition survival: (1, 0.5, 0) and (0.75, 1, 0): mean 3.25 / 6
    assert f["survival_mean"]["value"] == pytest.approx(3.25 / 6)
    assert agg["laws"]["lqr"]["survival_mean"]["value"] == pytest.approx(1 / 3)
    assert agg["laws"]["f"]["survival_per_condition"] == pytest.approx([0.875, 0.75, 0.0])
    # the oracle row is shown, labelled, and is not the law's score
    assert agg["laws"]["lqr" + ORACLE]["kind"] == "oracle" and agg["laws"]["lqr"]["kind"] == "classical"


def test_rms_score_against_the_best_surviving_law(agg):
    # reference: a: f's 4.5 (lqr survives nothing; the oracle row sets no reference); b: lqr's 3; dead: none -> 0
    # f-seed0: a 1 - 4/4.5, b 1 - 6/3 = -1, dead 0; f-seed1: a 1 - 5/4.5, b -1, dead 0
    want = np.mean([1 - 4 / 4.5, -1.0, 0.0, 1 - 5 / 4.5, -1.0, 0.0])
    assert agg["laws"]["f"]["score_mean"]["value"] == pytest.approx(want)
    # lqr survives nothing at a: -1; b: 0; dead: 0
    assert agg["laws"]["lqr"]["score_mean"]["value"] == pytest.approx(-1 / 3)
    # the oracle row is scored against the reference but does not set it (b: 2 < 3 stays out)
    assert agg["laws"]["lqr" + ORACLE]["score_mean"]["value"] == pytest.approx((1 - 8 / 4.5 + 1 - 2 / 3) / 3)


def test_probability_of_improvement_and_its_interval(agg):
    p = agg["families"]["f"]["probability_of_improvement"]["lqr"]
    # per condition: a both seeds beat lqr's 0 (1); b 0.5 < 1 and 1 == 1 (0 + ½)/2 = 0.25; dead ties ½
    assert p["value"] == pytest.approx((1 + 0.25 + 0.5) / 3)
    lo, hi = p["ci95"]
    assert lo <= p["value"] <= hi


def test_condition_tests_are_holm_corrected_sign_tests(agg):
    t = {x["condition"]: x for x in agg["tests"]}
    # a: family survival per record (1, 1, 1, 0.5) vs lqr (0, 0, 0, 0): 4 better, 0 worse, p = 2/16
    assert (t["a"]["a_better"], t["a"]["b_better"]) == (4, 0)
    assert t["a"]["p_value"] == pytest.approx(0.125)
    assert t["a"]["p_holm"] == pytest.approx(min(1.0, 3 * 0.125))
    assert all(x["verdict"] == "tie" for x in agg["tests"])  # four records cannot separate at 5 %
    text = verdict_report(agg, EVALS)
    assert "all in every aggregate" in text and "oracle" in text


def test_sign_test_is_mcnemar_for_one_seed():
    rng = np.random.default_rng(3)
    a, b = rng.random(60) < 0.7, rng.random(60) < 0.4
    s = paired_sign_test(a.astype(float), b.astype(float))
    m = mcnemar_exact(a, b)
    assert s["p_value"] == pytest.approx(m["p_value"]) and (s["a_better"], s["b_better"]) == (m["only_a"], m["only_b"])


def test_hierarchical_bootstrap_of_constant_data_has_zero_width():
    laws = {"x": {"v": np.full((3, 2, 5), 0.4)}}
    r = hierarchical_bootstrap(laws, lambda d: {"m": float(d["x"]["v"].mean())}, n_resamples=50)
    assert r["m"]["value"] == pytest.approx(0.4) and r["m"]["ci95"] == pytest.approx([0.4, 0.4])
    # and records resampled: a law varying only over records gets a non-degenerate interval
    v = np.zeros((1, 1, 40))
    v[0, 0, :20] = 1.0
    r = hierarchical_bootstrap({"x": {"v": v}}, lambda d: {"m": float(d["x"]["v"].mean())}, n_resamples=400)
    lo, hi = r["m"]["ci95"]
    assert lo < 0.5 < hi and hi - lo > 0.1


def test_joint_record_draws_keep_the_correlation_across_conditions():
    """Reference (analytic): conditions sharing their records with identical outcomes carry
    one condition's information, so the mean over C of them has the standard error of one
    condition, sqrt(p(1-p)/E); independent draws per condition would shrink it by sqrt(C)."""
    E, C = 200, 4
    v = np.zeros((1, C, E))
    v[0, :, : E // 2] = 1.0  # the same records survive at every condition
    stat = lambda d: {"m": float(d["x"]["v"].mean())}  # noqa: E731
    joint = hierarchical_bootstrap({"x": {"v": v}}, stat, n_resamples=800)["m"]["ci95"]
    apart = hierarchical_bootstrap({"x": {"v": v}}, stat, n_resamples=800, joint_records=False)["m"]["ci95"]
    se = np.sqrt(0.25 / E)
    assert joint[1] - joint[0] == pytest.approx(2 * 1.96 * se, rel=0.15)
    assert apart[1] - apart[0] == pytest.approx(2 * 1.96 * se / np.sqrt(C), rel=0.15)
