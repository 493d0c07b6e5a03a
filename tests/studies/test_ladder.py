"""The ladder and the stability scripts on tiny counts (benchmarks.studies.ladder, benchmarks.studies.stability).

References: their own contract — every law at every Mach number on the same reporting records
(identical seeds, so a law compared with itself ties exactly), the lqg-gust comparison table,
and the empirical margins read as the last passing grid point (a hand-made pass list).
"""

import numpy as np
import pytest


def test_tiny_ladder_on_common_reporting_records():
    from benchmarks.report.ladder import ladder_report
    from benchmarks.studies.ladder import run_ladder
    from flutter_env.evaluation.runs import PROTOCOL

    lad = run_ladder(("lqr-partial", "lqg-gust"), machs=(0.9,), episodes=4, duration=0.5)
    assert lad["records"]["seed_range"] == "reporting" and lad["records"]["seed"] == PROTOCOL.reporting_seed
    assert {r["controller"] for r in lad["rows"]} == {"lqr-partial", "lqg-gust"}
    assert all(len(e["survived"]) == 4 for e in lad["episodes"].values())
    text = ladder_report(lad)
    assert "lqg-gust against every law" in text and "paired ranking" in text


def test_empirical_margin_is_the_last_passing_grid_point():
    from benchmarks.studies.stability import _last_passing

    assert _last_passing([1, 2, 3, 4], [True, True, False, True]) == (2, False)
    assert _last_passing([1, 2, 3], [False, True, True]) == (None, False)
    assert _last_passing([1, 2, 3], [True, True, True]) == (3, True)


def test_empirical_margins_of_a_law_in_one_batch(monkeypatch):
    import benchmarks.studies.stability as st
    from agents.controllers.registry import make_controller
    from flutter_env.wings import get_wing

    monkeypatch.setattr(st, "GAIN_DB", (3.0, 30.0))
    monkeypatch.setattr(st, "DELAY_STEPS", (1, 40))
    law = make_controller("lqr-partial", get_wing("newsom"), 0.9)
    from flutter_env.evaluation.runs import PROTOCOL, wilson_interval

    e = st.empirical(law, 0.9, episodes=6, duration=1.0)
    s = e["survivors"]  # nominal, +3, +30 dB, -3, -30 dB, 1 and 40 steps of delay
    assert len(s) == 7 and e["nominal_passes"]
    ok = [wilson_interval(k, 6)[0] >= PROTOCOL.boundary_level for k in s]
    assert e["gain_margin_up_db"] == (30.0 if ok[2] else 3.0 if ok[1] else None)
    assert e["gain_margin_down_db"] == (-30.0 if ok[3] and ok[4] else -3.0 if ok[3] else None)
    assert e["delay_margin_ms"] == pytest.approx(80.0 if ok[5] and ok[6] else 2.0 if ok[5] else None)
    assert not ok[6]  # 80 ms of delay, seven times the linearised 11 ms: every episode diverges
    assert np.isfinite(e["env_steps"])


def test_a_stability_update_replaces_only_the_given_laws_rows():
    # Reference: the shipped stability record itself (results/stability/stability.json)
    import json
    from pathlib import Path

    import pytest

    from benchmarks.studies.stability import merged
    from flutter_env._validate import FlutterInputError

    old = json.loads((Path(__file__).resolve().parents[2] / "results" / "stability" / "stability.json").read_text())
    fresh = [{**r, "linearised": {"marker": True}} for r in old["rows"] if r["controller"] == "sac-partial"]
    res = merged(old, {**old, "rows": fresh}, ["sac-partial"])
    assert len(res["rows"]) == len(old["rows"])
    assert all(r.get("linearised") == {"marker": True} for r in res["rows"] if r["controller"] == "sac-partial")
    assert [r for r in res["rows"] if r["controller"] != "sac-partial"] == \
        [r for r in old["rows"] if r["controller"] != "sac-partial"]
    with pytest.raises(FlutterInputError, match="gain_grid_db differs"):
        merged(old, {**old, "gain_grid_db": [1.0]}, ["sac-partial"])
