"""flutter-bench submit: a law of one's own judged beside the shipped laws."""

import json

import numpy as np
import pytest

from agents.controllers.linear import design_law
from benchmarks.cli import main
from benchmarks.measure.split import load_split
from benchmarks.studies.submit import submit
from flutter_env.wings import NEWSOM


@pytest.fixture
def small_split(tmp_path):
    split = load_split().only("M0.9 q1.25", "M0.9 q2.25 (outside q)")
    p = tmp_path / "split.json"
    p.write_text(json.dumps(split.to_json()))
    return p


def _law_file(tmp_path):
    gains = design_law("lqr-partial", NEWSOM.model(0.9), 1.5).gains[0, 5:]
    p = tmp_path / "k.npz"
    np.savez(p, A=np.zeros((0, 0)), B=np.zeros((0, 12)), C=np.zeros((1, 0)), D=np.r_[gains, 0.0, 0.0][None, :],
             observation="partial")
    return p


def test_submitted_file_law_matches_lqr_partial_at_mach_09(tmp_path, small_split):
    # Reference: the registered lqr-partial law designed at Mach 0.9 (both conditions are Mach 0.9):
    # a file of its gains survives exactly as it does on the same records, and ties it in every test
    card = submit(_law_file(tmp_path), "my-lqr", tmp_path / "card", episodes=8, duration=2.0, n_resamples=50,
                  empirical_margins=False, split_path=small_split)
    v = card["verdict"]
    assert v["laws"]["my-lqr"]["survival_per_condition"] == v["laws"]["lqr-partial"]["survival_per_condition"]
    ties = [t for t in v["tests"] if t["family"] == "my-lqr" and t["classical"] == "lqr-partial"]
    assert ties and all(t["verdict"] == "tie" and t["difference"] == 0 for t in ties)
    assert (tmp_path / "card" / "card.md").read_text().startswith("# Submission card: my-lqr")
    assert card["margins"][0]["linearised"]["command"]["stable"]
    assert card["records"]["seed_range"] == "reporting"


def test_submit_refuses_bad_input_in_one_line(tmp_path, capsys):
    p = _law_file(tmp_path)
    assert main(["submit", str(p), "--name", "lqr-partial"]) == 2
    assert "is a shipped law's name" in capsys.readouterr().err
    assert main(["submit", str(p), "--name", "Bad Name"]) == 2
    assert "--name must be" in capsys.readouterr().err
    assert main(["submit", str(tmp_path / "nothing.txt"), "--name", "x"]) == 2
    assert "PATH must be a law file" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "card.json").write_text("{}")
    assert main(["submit", str(p), "--name", "x", "--out", str(tmp_path / "full")]) == 2
    assert "is not empty" in capsys.readouterr().err
