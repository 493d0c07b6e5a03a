"""The package as a user installs it: a wheel built from the checkout, installed outside it, runs
the commands a newcomer runs first (issue: a wheel that works from a fresh environment)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow  # builds a wheel and runs the commands in subprocesses


def test_the_wheel_runs_outside_the_checkout(tmp_path):
    # Reference: the same commands from the checkout (the rest of the suite); here only that
    # each one finds its data in the installed package and exits 0
    import shutil

    wheels, site, work, src = tmp_path / "wheels", tmp_path / "site", tmp_path / "elsewhere", tmp_path / "src"
    work.mkdir()
    # built from a copy of the sources: a checkout's own build/ may hold modules of an older layout,
    # which setuptools would put into the wheel
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns("build", "dist", ".venv", ".git", "results", "out", "runs",
                                                             "*.egg-info", "__pycache__", ".pytest_cache"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
                    str(src)], check=True, capture_output=True)
    wheel = next(wheels.glob("flutter_env-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    env = {**os.environ, "PYTHONPATH": str(site), "FLUTTER_ENV_CACHE": str(tmp_path / "cache")}
    # the studies' records are the checkout's, not the package's; the runtime data is installed
    assert not (site / "results").exists() and not (site / "benchmarks" / "results").exists()
    assert (site / "benchmarks" / "data" / "verdict-shipped" / "aggregate.json").is_file()

    def run(*argv: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, *argv], cwd=work, env=env, capture_output=True, text=True, timeout=900)

    where = run("-c", "import flutter_env, agents, benchmarks; print(flutter_env.__file__, agents.__file__, "
                      "benchmarks.__file__)")
    assert where.returncode == 0 and where.stdout.count(str(site)) == 3, where.stdout + where.stderr
    # a small file law: lqr-partial's gains on the partial state
    from agents.controllers.linear import design_law
    from flutter_env.wings import NEWSOM

    gains = design_law("lqr-partial", NEWSOM.model(0.9), 1.5).gains[0, 5:]
    np.savez(work / "k.npz", A=np.zeros((0, 0)), B=np.zeros((0, 12)), C=np.zeros((1, 0)),
             D=np.r_[gains, 0.0, 0.0][None, :], observation="partial")
    for argv in (["run", "--quick", "--out", "bench", "--no-progress"],
                 ["evaluate", "--controller", "ppo-partial", "--episodes", "2", "--duration", "1", "--json"],
                 ["submit", "k.npz", "--name", "my-law", "--episodes", "2", "--duration", "1", "--no-empirical"],
                 ["tasks", "--tasks", "FlutterSection-v0", "--episodes", "2", "--out", "tasks"]):
        r = run("-m", "benchmarks.cli", *argv)
        assert r.returncode == 0, (argv, r.stderr[-1500:])
    # reproduce rewrites a checkout's pages: from the installed package it says it needs one
    r = run("-m", "benchmarks.cli", "reproduce", "--quick")
    assert r.returncode == 2 and "is not one (an installed package)" in r.stderr and "Traceback" not in r.stderr, \
        r.stderr[-800:]
