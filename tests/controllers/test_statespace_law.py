"""Bring your own law: statespace:PATH controllers from .npz / .mat files."""

import io
import zipfile

import numpy as np
import pytest
import scipy.io

from agents.controllers.external import check_stabilising
from agents.controllers.linear import design_law
from agents.controllers.registry import check_controller, make_controller
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.runs import run_episodes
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
    with pytest.raises(FlutterInputError, match="A is not a real number array"):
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


_STATIC = {"A": np.zeros((0, 0)), "B": np.zeros((0, 12)), "C": np.zeros((1, 0)), "D": np.zeros((1, 12)),
           "observation": "partial"}


def _npy(array=None, header=None) -> bytes:
    b = io.BytesIO()
    if header is None:
        np.save(b, np.asarray(array), allow_pickle=False)
    else:  # a header only: the data it declares are never written
        np.lib.format.write_array_header_1_0(b, header)
    return b.getvalue()


def _zip(path, members: dict[str, bytes], compression=zipfile.ZIP_STORED):
    with zipfile.ZipFile(path, "w", compression=compression) as z:
        for k, v in members.items():
            z.writestr(f"{k}.npy", v)


def _crafted(kind, d):
    """One crafted law file of each kind the file reader must refuse before its data are used."""
    p = d / "law.npz"
    static = {k: _npy(v) for k, v in _STATIC.items()}
    if kind == "8 TiB declared A":
        _zip(p, {**static, "A": _npy(header={"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)})})
    elif kind == "unused 160 MB member":
        _zip(p, {**static, "unused": _npy(np.zeros(2 * 10**7))}, zipfile.ZIP_DEFLATED)
    elif kind == "complex A":
        np.savez(p, **{**_STATIC, "A": np.zeros((1, 1), complex), "B": np.zeros((1, 12)), "C": np.zeros((1, 1))})
    elif kind == "text dt":
        np.savez(p, **_STATIC, dt="0.01")
    elif kind == "3-D A":
        np.savez(p, **{**_STATIC, "A": np.zeros((2, 2, 2))})
    elif kind == "a .npy named .npz":
        np.save(d / "x.npy", np.zeros((1, 12)))
        (d / "x.npy").rename(p)
    elif kind == "truncated zip":
        np.savez(p, **_STATIC)
        p.write_bytes(p.read_bytes()[:200])
    elif kind == "cell dt (.mat)":
        p = d / "law.mat"
        scipy.io.savemat(p, {**_STATIC, "dt": np.array([["a"]], dtype=object)})
    elif kind == "complex D (.mat)":
        p = d / "law.mat"
        scipy.io.savemat(p, {**_STATIC, "D": np.zeros((1, 12)) + 1j})
    elif kind == "empty .mat":
        p = d / "law.mat"
        p.write_bytes(b"")
    return p


@pytest.mark.parametrize("kind, message", [
    ("8 TiB declared A", r"A declares shape \(1000000, 1000000\)"),
    ("unused 160 MB member", "unknown member 'unused'"),
    ("complex A", "A is complex"),
    ("text dt", "dt is not a real number array"),
    ("3-D A", r"A declares shape \(2, 2, 2\)"),
    ("a .npy named .npz", "not a readable .npz file"),
    ("truncated zip", "not a readable .npz file"),
    ("cell dt (.mat)", "dt is not a real number array"),
    ("complex D (.mat)", "D is complex"),
    ("empty .mat", "not a readable .mat file"),
])
def test_a_crafted_law_file_is_refused_from_its_headers(tmp_path, kind, message):
    # Reference: the .npy header format (numpy.lib.format) and MATLAB's directory (scipy.io.whosmat):
    # each refusal comes from what a member declares, before its data are decompressed, in one line
    import tracemalloc

    from agents.controllers.external import read_statespace

    p = _crafted(kind, tmp_path)
    tracemalloc.start()
    try:
        with pytest.raises(FlutterInputError, match=message) as e:
            read_statespace(p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "\n" not in str(e.value) and peak < 50e6, (str(e.value), peak)
