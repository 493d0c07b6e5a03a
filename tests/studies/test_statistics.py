"""Aggregate statistics (benchmarks.measure.statistics).

References: the interquartile mean's definition (scipy.stats.trim_mean at 25 %), a
degenerate bootstrap (no seed-to-seed variation: the interval is the point), and the
probability of improvement's values for dominating and identical laws.
"""

import numpy as np
import pytest

from benchmarks.measure.statistics import (
    iqm,
    iqm_ci,
    normalised_scores,
    performance_profile,
    probability_of_improvement,
)
from flutter_env._validate import FlutterInputError


def test_iqm_is_the_mean_of_the_middle_half():
    x = np.arange(1.0, 9.0)  # 1..8: the middle half is 3, 4, 5, 6
    assert iqm(x) == pytest.approx(4.5)


def test_stratified_bootstrap_interval():
    rng = np.random.default_rng(0)
    scores = rng.normal(0.2, 0.1, size=(6, 5))
    r = iqm_ci(scores, n_resamples=500)
    assert r["ci95"][0] < r["iqm"] < r["ci95"][1]
    flat = np.tile(np.linspace(-0.5, 0.5, 5), (6, 1))  # identical seeds: nothing to resample
    r0 = iqm_ci(flat, n_resamples=200)
    assert r0["ci95"][0] == pytest.approx(r0["iqm"], abs=1e-12) == pytest.approx(r0["ci95"][1], abs=1e-12)


def test_probability_of_improvement():
    rng = np.random.default_rng(1)
    y = rng.normal(0, 1, size=(5, 4))
    assert probability_of_improvement(y + 10, y, n_resamples=200)["probability"] == pytest.approx(1.0)
    assert probability_of_improvement(y, y, n_resamples=200)["probability"] == pytest.approx(0.5)
    p = probability_of_improvement(y + 0.5, y, n_resamples=300)
    assert 0.5 < p["probability"] < 1.0 and p["ci95"][0] <= p["probability"] <= p["ci95"][1]


def test_normalised_scores_and_profile():
    v = np.array([[1.0, np.nan], [0.5, 2.0]])
    s = normalised_scores(v, np.array([1.0, 1.0]), survival=np.array([[1, 0], [1, 1]]))
    assert s.tolist() == [[0.0, -1.0], [0.5, -1.0]]
    assert performance_profile(s, [-0.5, 0.25]).tolist() == [0.5, 0.25]
    with pytest.raises(FlutterInputError, match="reference"):
        normalised_scores(v, np.array([0.0, 1.0]))
    with pytest.raises(FlutterInputError, match="scores"):
        iqm_ci(np.array([1.0, 2.0]))
