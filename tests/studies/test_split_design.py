"""Test split v4's design (benchmarks.studies.split_design): the eligibility rule and the power
calculation — the formula against a Monte Carlo of the exact McNemar test it sizes."""

import numpy as np
import pytest

from benchmarks.measure.split import Split
from benchmarks.measure.statistics import mcnemar_exact
from benchmarks.studies.split_design import (
    BAND,
    CANDIDATES,
    GROUPS,
    REFERENCE_LAWS,
    choose,
    design_split,
    episodes_for_power,
)
from flutter_env._validate import FlutterInputError


def _survived(p_of):
    rng = np.random.default_rng(0)
    return {law: {c["name"]: (rng.random(100) < p_of(law, c)).tolist() for c in CANDIDATES}
            for law, _ in REFERENCE_LAWS}


def test_only_candidates_within_the_band_for_every_law_are_chosen_one_a_group():
    # lqg-gust survives everything but the q̄-outside group: only that group is eligible
    surv = _survived(lambda law, c: 0.5 if c["group"] == "q̄ outside" or law != "lqg-gust" else 1.0)
    pick = choose(surv)
    assert [c["group"] for c in CANDIDATES if c["name"] in pick["chosen"]] == ["q̄ outside"]
    assert set(pick["groups_without_eligible"]) == set(GROUPS) - {"q̄ outside"}
    for row in pick["candidates"]:
        assert row["eligible"] == all(BAND[0] <= v <= BAND[1] for v in row["validation_survival"].values())


def test_the_designed_split_is_a_valid_v4_split():
    surv = _survived(lambda law, c: 0.5)
    split, record = design_split(surv, tests=240)
    s = Split.from_json(split)
    assert s.version == 4 and len(s.conditions) == len(GROUPS) and s.episodes == record["power"]["episodes_needed"]
    with pytest.raises(FlutterInputError, match="no candidate condition"):
        design_split(_survived(lambda law, c: 1.0), tests=240)


def test_power_formula_against_a_monte_carlo_of_the_exact_mcnemar_test():
    n = episodes_for_power(0.2, tests=1)
    assert n == 155  # ((1.96 √0.2 + 0.8416 √0.19) / 0.1)²
    rng = np.random.default_rng(1)
    # discordant share 0.2 split 0.15 / 0.05: a survival difference of 0.10
    hits = 0
    for _ in range(400):
        u = rng.random(n)
        a = u < 0.15 + 0.4          # a survives: only-a (0.15) + both (0.4)
        b = (u >= 0.15) & (u < 0.6)  # b survives: both + only-b (0.05)
        hits += mcnemar_exact(a, b)["p_value"] < 0.05
    assert 0.72 < hits / 400 < 0.9
    assert episodes_for_power(0.2, tests=240) > n
    with pytest.raises(FlutterInputError, match="psi"):
        episodes_for_power(0.005, tests=1)
