"""flutter-bench compare: paired tests of two laws on common records (benchmarks/studies/compare.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from benchmarks.studies.compare import compare, joint_survival_difference
from flutter_env._validate import FlutterInputError


def _write(folder, name, survived: dict, seed=100):
    (folder / "evaluations").mkdir(parents=True, exist_ok=True)
    rows = [{"condition": c, "episode_data": {"seed": seed, "survived": list(map(int, s)),
                                              "rms_delta_deg_per_mps": [1.0 if x else None for x in s]}}
            for c, s in survived.items()]
    (folder / "evaluations" / f"{name}.json").write_text(json.dumps({"rows": rows}))


def test_mcnemar_holm_and_the_joint_bootstrap(tmp_path):
    # Reference: scipy's exact binomial test on the discordant pairs (McNemar's exact form), and
    # the joint bootstrap's defining property: laws equal on every record differ by 0 exactly
    rng = np.random.default_rng(0)
    a = {c: rng.random(200) < p for c, p in (("c1", 0.8), ("c2", 0.5))}
    b = {c: rng.random(200) < 0.5 for c in ("c1", "c2")}
    _write(tmp_path, "A", a)
    _write(tmp_path, "B", b)
    _write(tmp_path, "A2", a)
    res = compare([("A", "B"), ("A", "A2")], [tmp_path])
    t = res["tests"][0]
    n_ab, n_ba = int(np.sum(a["c1"] & ~b["c1"])), int(np.sum(~a["c1"] & b["c1"]))
    assert (t["only_a"], t["only_b"]) == (n_ab, n_ba)
    assert t["p_value"] == pytest.approx(stats.binomtest(n_ab, n_ab + n_ba, 0.5).pvalue)
    assert t["p_holm"] == pytest.approx(min(1.0, 4 * min(x["p_value"] for x in res["tests"])))  # the smallest
    assert t["verdict"] == "A better"
    same = res["aggregates"][1]
    assert same["difference"] == 0.0 and same["ci95"] == [0.0, 0.0]
    agg = res["aggregates"][0]
    assert agg["ci95"][0] < agg["difference"] < agg["ci95"][1]


def test_joint_resampling_keeps_a_shared_record_together():
    # Reference: A survives exactly the records B fails in condition 1 and B survives exactly
    # those A fails in condition 2; resampled jointly, the mean difference is 0 in every resample
    s = np.arange(100) % 2 == 0
    a = {"c1": (s, None, 0), "c2": (~s, None, 0)}
    b = {"c1": (~s, None, 0), "c2": (s, None, 0)}
    res = joint_survival_difference(a, b, ["c1", "c2"], n_resamples=500)
    assert res["difference"] == 0.0 and res["ci95"] == [0.0, 0.0]


def test_laws_on_other_records_or_missing_are_refused(tmp_path):
    _write(tmp_path, "A", {"c1": [1, 0, 1]})
    _write(tmp_path, "B", {"c1": [1, 0, 1]}, seed=7)
    with pytest.raises(FlutterInputError, match="are not on common records"):
        compare([("A", "B")], [tmp_path])
    with pytest.raises(FlutterInputError, match="no split evaluation of 'C'"):
        compare([("A", "C")], [tmp_path])


def test_the_contest_pairs_each_sides_best_law_per_condition(tmp_path):
    # Reference: the rule by hand. Condition c1: lqg-gust (classical) 90/100, h2-gust 80, ppo-partial
    # (learned) 60, sac-partial 70, the residual hybrid 100 (on neither side); c2: the learned side
    # ahead. The counts of the discordant pairs and scipy's exact binomial test give the p-values.
    from benchmarks.studies.compare import contest, contest_report

    n = 100
    idx = np.arange(n)
    laws = {"lqg-gust": (90, 40), "h2-gust": (80, 30), "ppo-partial": (60, 95), "sac-partial": (70, 20),
            "residual-lqg-gust": (100, 100), "open-loop": (100, 100)}
    for name, (k1, k2) in laws.items():
        _write(tmp_path, name, {"c1": idx < k1, "c2": idx < k2})
    res = contest(tmp_path, None)
    c1, c2 = res["tests"]
    assert (c1["a"], c1["b"], c2["a"], c2["b"]) == ("lqg-gust", "sac-partial", "lqg-gust", "ppo-partial")
    assert (c1["only_a"], c1["only_b"], c2["only_a"], c2["only_b"]) == (20, 0, 0, 55)
    assert c1["p_value"] == pytest.approx(stats.binomtest(20, 20, 0.5).pvalue)
    # Holm: c2's p is the smaller (doubled), c1's the larger (times one, at least the first's)
    assert c2["p_holm"] == pytest.approx(2 * c2["p_value"])
    assert c1["p_holm"] == pytest.approx(max(2 * c2["p_value"], c1["p_value"]))
    assert (c1["verdict"], c2["verdict"]) == ("classical better", "learned better")
    assert c1["laws"]["hybrid"] == ["residual-lqg-gust"] and "open-loop" not in sum(c1["laws"].values(), [])
    assert res["count"] == {"classical better": 1, "learned better": 1, "tie": 0}
    assert "Classical better at 1, learned better at 1, tie at 0 of 2 conditions." in contest_report(res)
