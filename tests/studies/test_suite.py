"""The benchmark suite (flutter-bench run)."""

import csv
import json

import pytest

from benchmarks.studies.grid import COLUMNS, Grid
from benchmarks.studies.suite import run_suite, tasks
from flutter_env._validate import FlutterInputError


def _tiny(**kw):
    base = dict(controllers=("open-loop", "lqr-partial", "ppo-partial"), machs=(0.9,), qbar_ratios=(0.8, 1.5),
                gust_intensities=(1.0,), episodes=2, duration=1.0, boundary_episodes=2, boundary_duration=1.0,
                boundary_step=0.25)
    base.update(kw)
    return Grid(**base)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    return out, run_suite(_tiny(), out, jobs=1, progress=False)


def test_tiny_grid_writes_every_file_with_schema(tiny_run):
    out, res = tiny_run
    for name in ("results.json", "results.csv", "report.md", "rms_survival_M0.9.png", "time_histories.png",
                 "psd.png", "eigenvalues.png", "survival_curves.png", "margins.png", "nyquist.png"):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text())
    assert data["schema_version"] == 3 and set(data["columns"]) == set(COLUMNS)
    assert data["records"]["seed_range"] == "reporting"
    assert len(data["rows"]) == 3 * 2
    for row in data["rows"]:
        assert set(row) == set(COLUMNS)
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and list(rows[0]) == list(COLUMNS)
    ol = [r for r in data["rows"] if r["controller"] == "open-loop"]
    assert {r["qbar_ratio"]: r["closed_loop_max_abs_eig"] > 1 for r in ol} == {0.8: False, 1.5: True}
    assert "| lqr-partial |" in res["headline"] and "GM up (dB)" in res["headline"]
    lqr = next(r for r in data["rows"] if r["controller"] == "lqr-partial" and r["qbar_ratio"] == 1.5)
    assert lqr["gain_margin_up_db"] > 6 and lqr["gain_margin_down_db"] < 0 and lqr["phase_margin_deg"] > 0


@pytest.mark.slow  # a pool of worker processes
def test_rerun_is_identical_and_resumes(tiny_run, tmp_path):
    out, _ = tiny_run
    first = (out / "results.json").read_text()
    # the same command twice: identical results.json
    run_suite(_tiny(), out, jobs=1, progress=False)
    assert (out / "results.json").read_text() == first
    # an interrupted run (some cells written) resumes to the same results
    part = tmp_path / "part"
    (part / "cells").mkdir(parents=True)
    ids = [t.id for t in tasks(_tiny())]
    for i in ids[: len(ids) // 2]:
        (part / "cells" / f"{i}.json").write_text((out / "cells" / f"{i}.json").read_text())
    run_suite(_tiny(), part, jobs=2, progress=False)
    assert (part / "results.json").read_text() == first


@pytest.mark.parametrize("kw, needle", [
    ({"controllers": ("lqr-bogus",)}, "unknown controller 'lqr-bogus'"),
    ({"machs": (1.0,)}, "mach must lie in"),
    ({"controllers": ("ppo:/nonexistent/run",)}, "policy file not found"),
])
def test_bad_options_fail_before_any_cell(tmp_path, kw, needle):
    with pytest.raises(FlutterInputError, match=needle):
        run_suite(_tiny(**kw), tmp_path / "x", jobs=1, progress=False)
    assert not (tmp_path / "x" / "cells").exists() or not any((tmp_path / "x" / "cells").iterdir())


def test_results_record_the_protocol_and_any_executor_gives_the_same_run(tiny_run, tmp_path):
    # Reference: the serial run of the fixture; the executor seam (map over tasks, results in
    # any order) must not change a byte of results.json
    out, _ = tiny_run
    data = json.loads((out / "results.json").read_text())
    assert data["protocol"] == _tiny().protocol.to_json() and data["protocol"]["boundary_ladder"][2] == 0.25

    class Reversed:
        def map(self, fn, items):
            for it in reversed(list(items)):
                yield it, fn(it), None

    run_suite(_tiny(), tmp_path / "rev", progress=False, executor=Reversed())
    assert (tmp_path / "rev" / "results.json").read_text() == (out / "results.json").read_text()
