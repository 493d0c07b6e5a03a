"""One design protocol, three disjoint record ranges (flutter_env.evaluation.runs.EvaluationProtocol).

References: the protocol's own contract — the training, validation and reporting seed ranges
are disjoint; every figure's default records lie in the range its role names (the suite, the
ladder and the test split: reporting; training's periodic evaluation and the design choices:
validation); the classical laws' constants are the choices recorded on validation records
(results/design_choice.json, written by python -m benchmarks.studies.design_choice).
"""

import json
from dataclasses import replace
from pathlib import Path

import pytest

from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.protocol import PROTOCOL

ROOT = Path(__file__).resolve().parents[2]


def test_seed_ranges_are_disjoint_and_each_default_is_in_its_range():
    from benchmarks.measure.split import load_split
    from benchmarks.studies.grid import Grid

    p = PROTOCOL
    assert p.training_seeds[1] <= p.validation_seeds[0] and p.validation_seeds[1] <= p.reporting_seeds[0]
    g = Grid()
    assert p.seed_range(g.seed, g.episodes) == "reporting"
    assert p.seed_range(g.seed + p.boundary_seed_offset, g.boundary_episodes) == "reporting"
    split = load_split()
    assert p.seed_range(split.seed, split.episodes) == "reporting"
    assert p.seed_range(p.training_eval_seed, p.training_eval_episodes) == "validation"
    assert p.seed_range(p.validation_seed, 64) == "validation"
    assert p.seed_range(0, 5) == "training"  # the sweep's training seeds
    assert p.seed_range(p.validation_seeds[1] - 1, 2) == "mixed"


@pytest.mark.parametrize("edit,match", [({"validation_seeds": (5_000, 60_000)}, "disjoint"),
                                        ({"reporting_seed": 20_000}, "reporting_seed"),
                                        ({"training_eval_seed": 70_000}, "training_eval_seed")])
def test_overlapping_or_misplaced_ranges_are_refused(edit, match):
    with pytest.raises(FlutterInputError, match=match):
        replace(PROTOCOL, **edit)


def test_classical_constants_are_the_choices_recorded_on_validation_records():
    from agents.controllers import h2, hinf

    rec = json.loads((ROOT / "results" / "design_choice.json").read_text())
    assert rec["seed_range"] == "validation" and rec["seed"] == PROTOCOL.validation_seed
    for (name, mach), rho in h2.RATE_WEIGHT.items():
        assert rec["laws"][name][f"{mach:g}"]["chosen"] == {"rate_weight": rho}, (name, mach)
    for mach, w in hinf.WEIGHTS.items():
        assert rec["laws"]["hinf-sensors"][f"{mach:g}"]["chosen"] == w, mach


def test_choice_rule_is_survivors_then_rms():
    from benchmarks.studies.design_choice import rank_key

    rows = [{"survivors": 10, "rms_delta_deg_per_mps": 4.0}, {"survivors": 12, "rms_delta_deg_per_mps": 5.0},
            {"survivors": 12, "rms_delta_deg_per_mps": 4.5}, {"survivors": 0, "rms_delta_deg_per_mps": None}]
    assert min(rows, key=rank_key) is rows[2]


def test_sensor_laws_are_judged_with_the_protocols_noise():
    assert PROTOCOL.observation_kwargs("sensors") == {"sensor_noise": PROTOCOL.sensor_noise}
    assert PROTOCOL.observation_kwargs("partial") == {}
