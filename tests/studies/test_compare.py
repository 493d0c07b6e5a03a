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
