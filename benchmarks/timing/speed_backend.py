"""Backend overhead and the Amdahl limit of the suite: the same grid on the local process pool
and on a local Ray of the same number of CPUs.

    python -m benchmarks.timing.speed_backend [--json] [--cpus 2] [--full]

For each backend: the wall time (start-up included), the task phase (first task submitted to
last result back), tasks per second over the task phase, and the serial part (everything
outside the task phase: reading the grid, assembling results.json, the report and its
figures, and the backend's start-up).  The Amdahl fraction is serial / (serial + cpus × task
phase), the share of one core's work that no cluster shortens; 1 / fraction bounds the
speed-up of any number of workers.  Both runs must give the same results.json.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from benchmarks.running.executors import ProcessExecutor, RayExecutor
from benchmarks.studies.grid import Grid
from benchmarks.studies.suite import run_suite
from benchmarks.timing._timing import print_results


class _Timed:
    """An executor wrapper that records when its task phase starts and ends."""

    def __init__(self, inner):
        self.inner, self.start, self.end, self.n = inner, None, None, 0

    def map(self, fn, items):
        items = list(items)
        self.start = time.perf_counter()
        for r in self.inner.map(fn, items):
            self.n += 1
            yield r
        self.end = time.perf_counter()


def _one(name: str, make, grid, root: Path, cpus: int) -> dict:
    t0 = time.perf_counter()
    ex = _Timed(make())
    run_suite(grid, root / name, progress=False, executor=ex)
    wall = time.perf_counter() - t0
    phase = ex.end - ex.start
    serial = wall - phase
    return {"wall_s": wall, "task_phase_s": phase, "tasks": ex.n, "tasks_per_s": ex.n / phase,
            "serial_s": serial, "amdahl_serial_fraction": serial / (serial + cpus * phase)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cpus", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="the full grid instead of --quick's")
    args = ap.parse_args()

    grid = Grid() if args.full else Grid.quick()
    res = {"cpus": args.cpus, "grid": "full" if args.full else "quick"}
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        res["local_pool"] = _one("local", lambda: ProcessExecutor(args.cpus), grid, root, args.cpus)
        res["ray"] = _one("ray", lambda: RayExecutor(num_cpus=args.cpus), grid, root, args.cpus)
        res["same_results_json"] = (root / "local" / "results.json").read_bytes() == \
            (root / "ray" / "results.json").read_bytes()
    res["ray_over_local_task_phase"] = res["ray"]["task_phase_s"] / res["local_pool"]["task_phase_s"]
    print_results(res, args.json)


if __name__ == "__main__":
    main()
