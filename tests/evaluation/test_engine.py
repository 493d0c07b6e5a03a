"""The evaluation engine (flutter_env.evaluation.engine) and the paired statistics it feeds.

References: the per-cell path it replaced (``benchmarks.timing.speed_suite.reference_cell``: one
stable-baselines3 twin per cell stepped with ``predict``), run on the same seeds; analytic
results for the statistics (an exponential time to failure, the binomial form of McNemar's
test, Holm's procedure by hand).
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from agents.controllers.registry import make_controller
from benchmarks.timing.speed_suite import reference_cell
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.envs.core import FlutterCore
from flutter_env.evaluation.engine import FollowUp, bytes_per_copy, run_batch
from flutter_env.evaluation.episodes import FAIL_ACTION, FAIL_DIVERGED, Cell, summarise
from flutter_env.evaluation.runs import read_boundary
from flutter_env.wings import NEWSOM


@pytest.mark.parametrize("name, duration", [("lqr-partial", 1.5), ("hinf-sensors", 1.5), ("ppo-partial-design", 1.5),
                                            ("rppo-sensors", 0.75)])  # the LSTM's per-cell path is the slow one
def test_engine_equals_the_per_cell_path(name, duration):
    law = make_controller(name, NEWSOM, 0.9)
    cells = [Cell(r, s) for r in (1.0, 1.5, 2.2) for s in (1.0, 1.83)]
    cfg = EnvConfig.from_kwargs(mach=0.9, observation=law.observation)
    eps, stats = run_batch(law, cfg, cells, 5, duration, seed=3)
    assert stats.copies == 30 and stats.env_steps < 30 * round(duration / cfg.dt)  # diverged copies were dropped
    some_failed = False
    for c, ep in zip(cells, eps):
        ref = reference_cell(law, {"mach": 0.9, "observation": law.observation, "qbar_ratio": c.qbar_ratio,
                                   "gust_intensity": c.gust_intensity}, 5, duration, 3)
        got = summarise(ep)
        assert got.survival_rate == ref["survival_rate"], c
        some_failed |= got.survival_rate < 1
        for k in ("td_rms_delta_deg_per_mps", "td_rms_delta_rate_deg_s_per_mps"):
            a, b = getattr(got, k), ref[k]
            # to 1e-6: the grouped products round in another order (ulps), which a saturating
            # actuator carries up to 2e-8 of the rms (measured, hinf-sensors at 1.83 m/s)
            assert (a is None) == (b is None) and (a is None or a == pytest.approx(b, rel=1e-6)), (c, k)
    assert some_failed  # the comparison covers episodes that end early


@pytest.mark.parametrize("name", ["lqg-sensors", "rppo-sensors"])
def test_a_follow_up_joining_a_running_batch_runs_the_episodes_it_runs_alone(name):
    # Reference: the follow-up's cells run as a batch of their own (each copy its own
    # generator: the same gust records, so the same episodes); the laws carry a state (an
    # observer's estimate, an LSTM's (h, c)) that must grow with the batch
    law = make_controller(name, NEWSOM, 0.9)
    cfg = EnvConfig.from_kwargs(mach=0.9, observation=law.observation)
    cells = [Cell(1.5, 1.0), Cell(2.6, 1.0, duration_s=0.2, seed=40, episodes=6)]  # the second ends first
    chosen = []

    def later(done):
        chosen.append([int(e.survived.sum()) for e in done])
        return [Cell(2.0, 1.0, duration_s=0.6, seed=70), Cell(2.5, 1.0, duration_s=0.4, seed=90, episodes=3)]

    eps, st = run_batch(law, cfg, cells, 4, 1.0, seed=5, follow_up=FollowUp((1,), later))
    assert st.follow_up_joined is True and len(eps) == 4 and len(chosen) == 1
    alone, _ = run_batch(law, cfg, later([]), 4, 1.0, seed=5)
    first, _ = run_batch(law, cfg, cells, 4, 1.0, seed=5)
    for a, b in zip(eps, first + alone):
        assert a.cell == b.cell
        np.testing.assert_array_equal(a.failure, b.failure)
        np.testing.assert_array_equal(a.steps, b.steps)
        np.testing.assert_allclose(a.rms_delta_deg_per_mps, b.rms_delta_deg_per_mps, rtol=1e-6)
    assert any((e.failure > 0).any() for e in eps[2:])  # the comparison covers failures after joining
    assert st.env_steps == sum(int(e.steps.sum()) + int((e.failure > 0).sum()) for e in eps)


def test_a_follow_up_that_cannot_join_runs_after_the_batch():
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    cfg = EnvConfig.from_kwargs(mach=0.9)
    fu = FollowUp((0,), lambda done: [Cell(1.2, 0.0)])  # σ_w = 0: another state size, another core
    eps, st = run_batch(law, cfg, [Cell(1.5, 1.0)], 3, 0.4, seed=2, follow_up=fu)
    alone, _ = run_batch(law, cfg, [Cell(1.2, 0.0)], 3, 0.4, seed=2)
    assert st.follow_up_joined is False and st.copies == 6
    np.testing.assert_allclose(eps[1].rms_delta_deg_per_mps, alone[0].rms_delta_deg_per_mps, rtol=1e-9)
    # a follow-up that would take the batch past its memory budget runs after it too
    per = bytes_per_copy(FlutterCore(1, cfg.replace(max_steps=2**62)))
    fu = FollowUp((0,), lambda done: [Cell(1.6, 1.0)])
    eps, st = run_batch(law, cfg, [Cell(1.5, 1.0)], 3, 0.4, seed=2, follow_up=fu, memory_budget=4 * per)
    assert st.follow_up_joined is False and st.sub_batches == 1 and len(eps) == 2
    none, st = run_batch(law, cfg, [Cell(1.5, 1.0)], 3, 0.4, seed=2, follow_up=FollowUp((0,), lambda done: []))
    assert st.follow_up_joined is None and len(none) == 1
    with pytest.raises(FlutterInputError, match="follow_up.after"):
        run_batch(law, cfg, [Cell(1.5, 1.0)], 3, 0.4, follow_up=FollowUp((3,), lambda done: []))


def test_per_copy_actuators_equal_an_environment_built_with_them():
    # Reference: the per-cell path on an environment whose actuator is the cell's (a linear
    # law keeps its gains and command scale whatever the actuator)
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    cells = [Cell(1.5, 1.0), Cell(1.5, 1.0, authority=0.7), Cell(1.5, 1.0, actuator_lag=0.01)]
    eps, _ = run_batch(law, EnvConfig.from_kwargs(mach=0.9), cells, 4, 2.0, seed=11)
    for ep, extra in zip(eps, ({}, {"authority": 0.7}, {"actuator_lag": 0.01})):
        ref = reference_cell(law, {"mach": 0.9, "qbar_ratio": 1.5, **extra}, 4, 2.0, 11)
        got = summarise(ep)
        assert got.survival_rate == ref["survival_rate"]
        assert got.td_rms_delta_deg_per_mps == pytest.approx(ref["td_rms_delta_deg_per_mps"], rel=1e-8)


def test_a_cell_is_the_same_whatever_shares_its_batch_and_memory_splits_change_nothing():
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    cfg = EnvConfig.from_kwargs(mach=0.9)
    alone, _ = run_batch(law, cfg, [Cell(1.5, 1.0)], 6, 1.0, seed=5)
    many, _ = run_batch(law, cfg, [Cell(1.2, 1.0), Cell(1.5, 1.0), Cell(2.5, 1.83)], 6, 1.0, seed=5)
    split, st = run_batch(law, cfg, [Cell(1.2, 1.0), Cell(1.5, 1.0), Cell(2.5, 1.83)], 6, 1.0, seed=5,
                          memory_budget=1)
    assert st.sub_batches == 3 and st.largest_batch == 6 and st.memory_estimate_bytes > 0
    # the same cell in a batch of 18 rows or of 6 (and a split batch): the rows' products may take
    # another BLAS kernel (measured 1.4e-9 relative with numpy 2.x's OpenBLAS): equal to 1e-8
    np.testing.assert_allclose(many[1].rms_delta_deg_per_mps, alone[0].rms_delta_deg_per_mps, rtol=1e-8)
    for a, b in zip(many, split):
        np.testing.assert_array_equal(a.failure, b.failure)
        np.testing.assert_allclose(a.rms_delta_deg_per_mps, b.rms_delta_deg_per_mps, rtol=1e-8)


@pytest.mark.parametrize("name, table", [("lqr-partial", True), ("hinf-sensors", True), ("rppo-sensors", False)])
def test_cells_at_several_mach_numbers_in_one_batch_are_each_mach_numbers_own(name, table):
    # Reference: a batch of each Mach number's cells alone (the batch's per-Mach path); a
    # table of laws (one designed at each Mach number, an observer's state per law) or one
    # network acting at every Mach number
    machs = (0.8, 0.9, 0.95)
    law = {m: make_controller(name, NEWSOM, m) for m in machs} if table else make_controller(name, NEWSOM, 0.9)
    obs = (law[0.9] if table else law).observation
    cfg = EnvConfig.from_kwargs(mach=0.9, observation=obs)
    cells = [Cell(1.5, 1.0, mach=0.8), Cell(1.25, 1.0), Cell(1.5, 1.0, mach=0.95), Cell(2.2, 1.83),
             Cell(1.5, 1.0, authority=0.7)]
    eps, st = run_batch(law, cfg, cells, 5, 1.0, seed=3)
    assert st.sub_batches == 1 and st.copies == 25
    for c, ep in zip(cells, eps):
        m = 0.9 if c.mach is None else c.mach
        own, _ = run_batch(law[m] if table else law, cfg.replace(mach=m), [replace(c, mach=None)], 5, 1.0, seed=3)
        np.testing.assert_array_equal(ep.failure, own[0].failure)
        np.testing.assert_array_equal(ep.steps, own[0].steps)
        # to 1e-6, as against the per-cell path: the products grouped otherwise round otherwise
        # (ulps; a float32 network's, 1e-7 of an rms, measured on rppo-sensors)
        np.testing.assert_allclose(ep.rms_delta_deg_per_mps, own[0].rms_delta_deg_per_mps, rtol=1e-6)
    assert any((e.failure > 0).any() for e in eps) and any(e.survived.any() for e in eps)


def test_mach_numbers_one_core_cannot_hold_run_as_their_own_batches():
    # obs_scale="unit" scales the observation by each Mach number's own reference rms: no one
    # core holds two, so each Mach number runs as its own sub-batch, with the same episodes
    law = {m: make_controller("lqr-partial", NEWSOM, m) for m in (0.8, 0.9)}
    cfg = EnvConfig.from_kwargs(mach=0.9, obs_scale="unit")
    cells = [Cell(1.5, 1.0, mach=0.8), Cell(1.5, 1.0)]
    eps, st = run_batch(law, cfg, cells, 3, 0.4, seed=1)
    assert st.sub_batches == 2
    own, _ = run_batch(law[0.8], cfg.replace(mach=0.8), [Cell(1.5, 1.0)], 3, 0.4, seed=1)
    np.testing.assert_array_equal(eps[0].rms_delta_deg_per_mps, own[0].rms_delta_deg_per_mps)
    with pytest.raises(FlutterInputError, match=r"no law at Mach \[0.95\]"):
        run_batch(law, cfg, [Cell(1.5, 1.0, mach=0.95)], 3, 0.4)
    with pytest.raises(FlutterInputError, match="mach"):
        Cell(1.5, mach=1.2)


class _NaNFor:
    """lqr-partial, but a NaN action for copies whose first observation entry is negative."""

    observation = "partial"

    def __init__(self, law):
        self.law = law

    def for_env(self, env):
        self.bound = self.law.for_env(env)
        return self

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a, _ = self.bound.predict(obs)
        a = np.array(a, dtype=float)
        a[np.asarray(obs)[:, 0] < 0] = np.nan
        return a, state


def test_a_nan_action_ends_that_copy_as_a_failure_not_the_batch():
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    cfg = EnvConfig.from_kwargs(mach=0.9)
    eps, _ = run_batch(_NaNFor(law), cfg, [Cell(1.2, 1.0)], 8, 1.0, seed=0)
    ep = eps[0]
    assert np.all(ep.failure == FAIL_ACTION) and ep.steps.max() < 200  # every copy meets a negative entry soon
    r = summarise(ep)
    assert r.survival_rate == 0.0 and r.failures_action_not_finite == 8 and r.td_rms_delta_deg_per_mps is None
    assert ep.to_json()["failures"] == {"diverged": 0, "action not finite": 8}
    assert FAIL_DIVERGED != FAIL_ACTION


@pytest.mark.parametrize("make, needle", [
    (lambda: Cell(0.0), "qbar_ratio"),
    (lambda: Cell(60.0), "qbar_ratio"),
    (lambda: Cell(1.5, -1.0), "gust_intensity"),
])
def test_bad_cells_are_refused_naming_the_parameter(make, needle):
    with pytest.raises(FlutterInputError, match=needle):
        make()


def test_bad_batches_are_refused_before_any_step():
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    cfg = EnvConfig.from_kwargs(mach=0.9)
    with pytest.raises(FlutterInputError, match="episodes must be an integer >= 1"):
        run_batch(law, cfg, [Cell(1.5)], 0, 1.0)
    with pytest.raises(FlutterInputError, match="duration must be at least one step"):
        run_batch(law, cfg, [Cell(1.5)], 2, 1e-4)
    with pytest.raises(FlutterInputError, match="at least one cell"):
        run_batch(law, cfg, [], 2, 1.0)
    with pytest.raises(FlutterInputError, match="Mach number must be fixed"):
        from flutter_env.evaluation.distributions import Choice

        run_batch(law, EnvConfig.from_kwargs(mach=Choice(0.7, 0.9)), [Cell(1.5)], 2, 1.0)


def test_read_boundary_reports_where_the_curve_is_not_monotone():
    # a hand-made curve of 64 episodes a ratio: passes to 1.4, fails at 1.5, passes again at 1.7
    r = np.array([1.0, 1.2, 1.4, 1.5, 1.6, 1.7, 1.8])
    k = np.array([64, 60, 50, 20, 10, 50, 0])
    b = read_boundary(r, k, 64, 0.5)
    assert b["found"] and b["qbar_ratio"] == 1.4 and b["bracket"] == [1.4, 1.5]
    kinds = {x["kind"] for x in b["non_monotone"]}
    assert "passes again above the first failure" in kinds
    assert "survival significantly higher at the higher ratio" in kinds
    assert read_boundary(r, np.array([64, 64, 60, 40, 30, 5, 0]), 64, 0.5)["non_monotone"] == []


def test_kaplan_meier_of_an_exponential_time_to_failure():
    # Reference: T ~ Exp(λ) censored at D: median ln 2 / λ, constant hazard λ
    from benchmarks.measure.statistics import kaplan_meier

    lam, D = 0.2, 10.0
    t = np.random.default_rng(0).exponential(1 / lam, 4000)
    km = kaplan_meier(np.minimum(t, D), t <= D, D)
    assert km["median_time_to_failure_s"] == pytest.approx(math.log(2) / lam, rel=0.05)
    assert all(h == pytest.approx(lam, rel=0.15) for h in km["hazard_per_s"])
    never = kaplan_meier(np.full(10, D), np.zeros(10, bool), D)
    assert never["median_time_to_failure_s"] is None and never["survival"][-1] == 1.0


def test_mcnemar_holm_and_the_paired_difference_by_hand():
    from scipy.stats import binomtest

    from benchmarks.measure.statistics import holm, mcnemar_exact, paired_difference

    a = np.array([1] * 30 + [1] * 9 + [0] * 2 + [0] * 9, bool)
    b = np.array([1] * 30 + [0] * 9 + [1] * 2 + [0] * 9, bool)
    m = mcnemar_exact(a, b)
    assert (m["only_a"], m["only_b"], m["both"], m["neither"]) == (9, 2, 30, 9)
    assert m["p_value"] == pytest.approx(binomtest(9, 11, 0.5).pvalue)  # 0.0654
    assert mcnemar_exact(a, a)["p_value"] == 1.0
    assert holm([0.01, 0.04, 0.03, 0.5]) == pytest.approx([0.04, 0.09, 0.09, 0.5])
    x = np.random.default_rng(1).normal(5.0, 0.3, 200)
    d = paired_difference(x + 0.2, x + np.random.default_rng(2).normal(0.0, 0.05, 200))
    assert d["ci95"][0] < 0.2 < d["ci95"][1] + 0.02 and d["pairs"] == 200
