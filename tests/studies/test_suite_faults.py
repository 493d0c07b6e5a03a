"""The suite, its cache and its workers under damage, failures and signals (the robustness issue).

Each test names the failure it pins; each failed on the code before the fix."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import flutter_env  # noqa: F401
from benchmarks.studies.grid import Grid
from benchmarks.studies.suite import TASK_KINDS, SuiteError, run_suite, tasks
from flutter_env._validate import FlutterInputError
from flutter_env.records.cache import cached_array, key_of

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "agents" / "policies" / "ppo-partial"


# -- the suite ---------------------------------------------------------------------------------------

def _tiny(**kw):
    base = dict(controllers=("open-loop", "lqr-partial"), machs=(0.9,), qbar_ratios=(1.5,), gust_intensities=(1.0,),
                episodes=2, duration=0.5, boundary_episodes=2, boundary_duration=0.5, boundary_step=0.25)
    base.update(kw)
    return Grid(**base)


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    run_suite(_tiny(), out, jobs=1, progress=False)
    return out


@pytest.mark.parametrize("damage", ["random", "empty_object", "list", "directory", "edited_value"])
def test_damaged_cells_are_moved_aside_and_recomputed(suite_run, tmp_path, damage):
    run = tmp_path / "run"
    shutil.copytree(suite_run, run)
    cell = next(p for p in sorted((run / "cells").glob("law_*.json")))
    if damage == "random":
        cell.write_bytes(os.urandom(200))
    elif damage == "empty_object":
        cell.write_text("{}")
    elif damage == "list":
        cell.write_text("[1, 2]")
    elif damage == "directory":
        cell.unlink()
        cell.mkdir()
    else:  # valid JSON, wrong value: the checksum catches it
        d = json.loads(cell.read_text())
        d["result"]["survival_rate"] = 0.123
        cell.write_text(json.dumps(d))
    run_suite(_tiny(), run, jobs=1, progress=False)
    assert (run / "results.json").read_text() == (suite_run / "results.json").read_text()
    assert any((run / "cells" / ".damaged").iterdir())


def test_cells_are_keyed_by_policy_content(tmp_path):
    from safetensors.torch import load_file, save_file

    pol = tmp_path / "pol"
    shutil.copytree(SHIPPED, pol)
    g = _tiny(controllers=(f"ppo:{pol}",))
    before = [t.id for t in tasks(g)]
    w = load_file(str(pol / "policy.safetensors"))
    w["action_net.weight"] = w["action_net.weight"] * 0.5
    save_file(w, str(pol / "policy.safetensors"))
    assert not set(before) & {t.id for t in tasks(g)}


def test_results_json_has_no_nan_tokens():
    from flutter_env.records.files import finite_or_null

    assert finite_or_null({"a": [1.0, float("nan"), float("inf")], "b": np.float64("nan")}) == {
        "a": [1.0, None, None], "b": None}


def test_garbage_policy_fails_before_any_cell(tmp_path):
    pol = tmp_path / "pol"
    shutil.copytree(SHIPPED, pol)
    (pol / "policy.safetensors").write_bytes(b"garbage")
    with pytest.raises(FlutterInputError, match="damaged"):
        run_suite(_tiny(controllers=("lqr-partial", f"ppo:{pol}")), tmp_path / "x", jobs=1, progress=False)
    assert not any((tmp_path / "x" / "cells").glob("*.json"))


def test_a_failing_task_keeps_every_other_cell(tmp_path, monkeypatch):
    real = TASK_KINDS["law"]

    def broken(t):
        if t.controller == "lqr-partial":
            raise RuntimeError("boom")
        return real(t)

    monkeypatch.setitem(TASK_KINDS, "law", broken)
    with pytest.raises(SuiteError, match="(?s)1 of 2 tasks failed.*law_lqr-partial.*boom"):
        run_suite(_tiny(), tmp_path, jobs=1, progress=False)
    assert len(list((tmp_path / "cells").glob("*.json"))) == 1
    assert not (tmp_path / "results.json").exists()


def _as_from_a_shell() -> None:
    """The child starts as a shell starts a command: SIGINT unblocked and at its default (a library
    loaded earlier in this test process may have blocked it in the mask a child inherits)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT, signal.SIGTERM])
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_and_sigterm_stop_the_pool_and_kill_leaves_no_worker(tmp_path):
    argv = [sys.executable, "-m", "benchmarks.cli", "run", "--controllers", "lqr-partial,open-loop", "--machs", "0.9",
            "--qbar-ratios", "1,1.25,1.5,1.75,2", "--gust-intensities", "1", "--episodes", "4", "--duration", "30",
            "--jobs", "2", "--no-progress"]
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        out = tmp_path / sig.name
        proc = subprocess.Popen(argv + ["--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
                                preexec_fn=_as_from_a_shell)
        deadline = time.time() + 120
        workers: list[str] = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.3)
            workers = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
        time.sleep(1.0)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)  # a generous deadline: the outcome is checked, not a timing
        if sig != signal.SIGKILL:  # Ctrl-C and a scheduler's stop: what was kept, how to continue
            assert proc.returncode == (130 if sig == signal.SIGINT else 143), err.decode()[-800:]
            assert b"rerun the same command to resume" in err and b"Traceback" not in err
            assert (b"(SIGTERM)" in err) == (sig == signal.SIGTERM)
        time.sleep(2.0)
        alive = [w for w in workers if Path(f"/proc/{w}").exists()]
        assert not alive, (sig, alive)


# -- the cache ---------------------------------------------------------------------------------------

def test_cache_entry_that_is_a_directory_is_replaced_and_no_tmp_is_left(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))
    from flutter_env.records.cache import entry_key

    key = key_of("dir", 1)
    (tmp_path / f"t-{entry_key(key)[:32]}.npz").mkdir()
    calls = []
    cached_array("t", key, lambda: calls.append(1) or np.ones(3))
    cached_array("t", key, lambda: calls.append(1) or np.ones(3))
    assert len(calls) == 1 and not list(tmp_path.glob("*.tmp"))


def test_cache_write_failure_warns_and_leaves_no_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))

    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full_disk)
    with pytest.warns(RuntimeWarning, match="cannot be written"):
        out = cached_array("t", key_of("full", 2), lambda: np.arange(3.0))
    assert np.array_equal(out, np.arange(3.0)) and not list(tmp_path.glob("*.tmp"))



def _die_once(item):
    """A task that kills its own worker the first time it runs (a marker file remembers)."""
    import os
    import signal as sig
    from pathlib import Path as P

    marker, value = item
    if marker and not P(marker).exists():
        P(marker).write_text("died")
        os.kill(os.getpid(), sig.SIGKILL)
    return value * 2


@pytest.mark.slow  # a pool of worker processes
def test_a_killed_worker_is_rerun_not_a_hang(tmp_path):
    # Reference: the same tasks run serially; a worker SIGKILLed mid-task loses its task, which
    # the executor reruns in a rebuilt pool
    from benchmarks.running.executors import ProcessExecutor

    items = [(None, 1), (str(tmp_path / "m"), 2), (None, 3)]
    got = sorted((it[1], res, err) for it, res, err in ProcessExecutor(2).map(_die_once, items))
    assert got == [(1, 2, None), (2, 4, None), (3, 6, None)]
    assert (tmp_path / "m").exists()
