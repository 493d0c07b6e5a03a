"""The evaluation's intervals and boundaries: Wilson against scipy, the open loop's survival
boundary against its flutter point."""


import pytest

from agents.controllers.registry import make_controller
from flutter_env.wings import NEWSOM


def test_wilson_interval_matches_scipy():
    # Reference: scipy.stats.binomtest(...).proportion_ci(method="wilson")
    from scipy.stats import binomtest

    from flutter_env.evaluation.runs import wilson_interval

    for k, n in ((0, 16), (12, 16), (16, 16), (5, 8)):
        ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        lo, hi = wilson_interval(k, n)
        assert lo == pytest.approx(ref.low, abs=1e-9) and hi == pytest.approx(ref.high, abs=1e-9)


def test_survival_boundary_of_the_open_loop_is_its_flutter_point():
    # Reference: the open loop's own flutter point (ratio 1 by definition): with no control the
    # wing survives below it and diverges above, so the survival curve falls through the
    # protocol's level near 1, and the refinement brackets it at the fine step
    from dataclasses import replace

    from flutter_env.evaluation.runs import PROTOCOL, survival_curve, wilson_interval

    law = make_controller("open-loop", NEWSOM, 0.9)
    p = replace(PROTOCOL, boundary_episodes=8, boundary_duration_s=3.0, boundary_ladder=(0.6, 1.6, 0.1),
                boundary_refine_step=0.02)
    res = survival_curve(law, {"observation": "partial", "mach": 0.9}, p)
    assert res["found"] and 0.9 <= res["qbar_ratio"] <= 1.2
    a, b = res["bracket"]
    assert 0 < b - a <= 0.02 + 1e-9
    cv = dict(zip(res["curve"]["qbar_ratio"], res["curve"]["survived"]))
    assert wilson_interval(cv[a], 8)[0] >= 0.5 > wilson_interval(cv[b], 8)[0]
    assert cv[0.6] == 8 and cv[1.6] == 0 and res["non_monotone"] == []
