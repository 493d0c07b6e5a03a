"""Registered task ids in tiers (flutter_env.tasks)."""

import gymnasium as gym
import numpy as np
import pytest

import flutter_env
from flutter_env._validate import FlutterInputError
from flutter_env.tasks import ALIASES, TASKS, task
from flutter_env.wings import get_wing


@pytest.mark.parametrize("tid", list(TASKS))
def test_every_task_makes_steps_and_checks(tid):
    env = gym.make(tid)
    assert env.spec.kwargs == TASKS[tid].kwargs and tid.endswith(f"-v{TASKS[tid].version}")
    o, _ = env.reset(seed=1)
    assert env.observation_space.contains(o)
    o, r, term, trunc, info = env.step(np.zeros(1, dtype=np.float32))
    assert np.isfinite(r) and env.observation_space.contains(o)


def test_alias_is_the_paper_wing_task():
    a, b = gym.make("FlutterSuppression-v0"), gym.make(ALIASES["FlutterSuppression-v0"])
    np.testing.assert_array_equal(a.reset(seed=5)[0], b.reset(seed=5)[0])
    assert task("FlutterSuppression-v0") is TASKS["FlutterPaperWing-v0"]


def test_unknown_task_is_one_line():
    with pytest.raises(FlutterInputError, match="unknown task 'FlutterNope-v0'; valid: FlutterSection-v0"):
        task("FlutterNope-v0")


def test_easy_section_keeps_hodges_pierce_speed_index():
    # Reference: Hodges & Pierce problem 5.5, U_F/(b ω_α) = 2.1839, ω_F/ω_α = 0.6490; the
    # dimensional scale leaves both unchanged, one Roger lag costs -2.3 % / -5.6 % (decisions)
    w = get_wing("typical-section-flap")
    fp = w.model().flutter()
    ix = w.flutter_indices(fp)
    assert ix["speed_index"] == pytest.approx(2.1839, rel=0.03)
    assert ix["frequency_ratio"] == pytest.approx(0.6490, rel=0.06)
    assert w.density == pytest.approx(1.225, rel=1e-12)


def test_medium_goland_doublet_lattice_flutter():
    # Reference: Goland & Luke 137.2 m/s, 70.7 rad/s (strip); finite-span (3-D) aerodynamics
    # unload the tip, so the doublet lattice flutters higher, within 10 %
    fp = get_wing("goland-dlm").model().flutter()
    assert 137.2 < fp.velocity < 1.10 * 137.2
    assert fp.omega == pytest.approx(70.7, rel=0.05)


def test_plant_of_a_task_wing():
    P = flutter_env.plant("typical-section-flap", 0.2, 1.2, dt=0.002, limits="paper")
    assert P.state_labels[:6] == ["q1", "q2", "q1_dot", "q2_dot", "q1_ddot", "q2_ddot"]
    assert np.abs(np.linalg.eigvals(P.A)).max() > 1  # above its flutter q̄: unstable
