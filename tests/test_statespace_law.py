"""Bring your own law: statespace:PATH controllers from .npz / .mat files."""

import numpy as np
import pytest
import scipy.io

from agents.controllers.external import check_stabilising
from agents.controllers.linear import design_law
from agents.controllers.registry import check_controller, make_controller
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation import run_episodes
from flutter_env.wings import NEWSOM


def _partial_gains():
    law = design_law("lqr-partial", NEWSOM.model(0.9), 1.5)
    return np.r_[law.gains[0, 5:], 0.0, 0.0][None, :]  # on [q̇, q̈, δ, δ̇]


def _metrics(name):
    law = make_controller(name, NEWSOM, 0.9)
    r = run_episodes(law, {"mach": 0.9, "qbar_ratio": 1.5, "observation": "partial"}, episodes=3, duration=2.0,
                     seed=100000)
    return r["survival_rate"], r["td_rms_delta_deg_per_mps"]


def test_static_file_law_equals_lqr_partial(tmp_path):
    # Reference: the registered lqr-partial law (the paper's Table 3 gains), the same records
    p = tmp_path / "k.npz"
    np.savez(p, A=np.zeros((0, 0)), B=np.zeros((0, 12)), C=np.zeros((1, 0)), D=_partial_gains(),
             observation="partial")
    a, b = _metrics(f"statespace:{p}"), _metrics("lqr-partial")
    assert a[0] == b[0] and a[1] == pytest.approx(b[1], rel=1e-6)


def test_dynamic_continuous_mat_law_with_an_inert_state(tmp_path):
    # Reference: the same; a stable state the output does not read changes nothing, and Tustin
    # keeps a static feed-through exact
    p = tmp_path / "k.mat"
    scipy.io.savemat(p, {"A": [[-5.0]], "B": np.ones((1, 12)), "C": [[0.0]], "D": _partial_gains(),
                         "observation": "partial", "dt": 0.0})
    a, b = _metrics(f"statespace:{p}"), _metrics("lqr-partial")
    assert a[0] == b[0] and a[1] == pytest.approx(b[1], rel=1e-6)


@pytest.mark.parametrize("arrays, message", [
    ({"A": np.zeros((2, 2)), "B": np.zeros((2, 12)), "C": np.zeros((1, 3)), "D": np.zeros((1, 12))},
     r"inconsistent shapes: C \(1, 3\) \(want \(1, 2\)\)"),
    ({"A": np.zeros((0, 0)), "B": np.zeros((0, 12)), "C": np.zeros((1, 0))}, "missing D"),
    ({"A": [[np.nan]], "B": np.zeros((1, 12)), "C": [[0.0]], "D": np.zeros((1, 12))}, "A must be a finite"),
])
def test_bad_files_are_one_line_errors(tmp_path, arrays, message):
    p = tmp_path / "k.npz"
    np.savez(p, observation="partial", **arrays)
    with pytest.raises(FlutterInputError, match=message):
        check_controller(f"statespace:{p}")


def test_wrong_observation_size_unstable_law_and_pickles_are_refused(tmp_path):
    p = tmp_path / "small.npz"
    np.savez(p, A=np.zeros((0, 0)), B=np.zeros((0, 5)), C=np.zeros((1, 0)), D=np.zeros((1, 5)),
             observation="partial")
    with pytest.raises(FlutterInputError, match="D has 5 columns, the 'partial' observation of 'newsom' has 12"):
        check_stabilising(make_controller(f"statespace:{p}", NEWSOM, 0.9), NEWSOM, 0.9, 1.5, {})
    p = tmp_path / "zero.npz"  # δ = 0 above the flutter speed: unstable by construction
    np.savez(p, A=np.zeros((0, 0)), B=np.zeros((0, 12)), C=np.zeros((1, 0)), D=np.zeros((1, 12)),
             observation="partial")
    with pytest.raises(FlutterInputError, match=r"is unstable \(max \|μ\| = 1\.0"):
        check_stabilising(make_controller(f"statespace:{p}", NEWSOM, 0.9), NEWSOM, 0.9, 1.5, {})
    p = tmp_path / "obj.npz"
    np.savez(p, A=np.array([object()], dtype=object), B=0, C=0, D=0, observation="partial")
    with pytest.raises(FlutterInputError, match="not a readable .npz file"):
        check_controller(f"statespace:{p}")
    with pytest.raises(FlutterInputError, match="must end in .npz or .mat"):
        check_controller(f"statespace:{tmp_path / 'k.txt'}")


def test_every_command_refuses_an_unstable_file_law(tmp_path, capsys):
    # Reference: the zero law above the flutter speed (open loop: unstable); run --add refuses it
    # as evaluate and submit do, before any cell runs
    from benchmarks.cli import main

    p = tmp_path / "zero.npz"
    np.savez(p, A=np.zeros((0, 0)), B=np.zeros((0, 12)), C=np.zeros((1, 0)), D=np.zeros((1, 12)),
             observation="partial")
    for argv in (["run", "--quick", "--controllers", "lqr-partial", "--add", f"statespace:{p}",
                  "--out", str(tmp_path / "r")], ["evaluate", "--controller", f"statespace:{p}"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "is unstable" in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "r").exists()
