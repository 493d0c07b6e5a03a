"""The cost of each task's plant: its state size and the speed of its environment.

    python -m benchmarks.timing.speed_tasks [--json] [--steps N] [--tasks ID,ID,...]

Per registered task (default every one): the plant's states (n_plant: 3n for the paper's one
lag, (2 + L) n for L lags), the sampled condition's states with the gust filter (nz), steps/s
of the single environment (the raw class) and environment steps/s of the batched twin (256
copies), both in the open loop at the task's own condition (zero action: episodes end by
divergence and resets weigh, the same for every task), so a -v1 task's figure beside its -v0's
is the cost of its better rational fit.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from benchmarks.timing._timing import rate
from flutter_env.envs import FlutterSuppressionEnv
from flutter_env.envs.vector import FlutterVectorEnv
from flutter_env.tasks import TASKS, task


def measure(task_id: str, steps: int) -> dict:
    kw = dict(task(task_id).kwargs)
    env = FlutterSuppressionEnv(**kw)
    env.reset(seed=0)
    a1 = np.zeros(1, dtype=np.float32)

    def one():
        _, _, term, trunc, _ = env.step(a1)
        if term or trunc:
            env.reset()

    venv = FlutterVectorEnv(256, **kw)
    venv.reset(seed=0)
    a256 = np.zeros((256, 1), dtype=np.float32)
    core = env.core
    return {"task": task_id, "n_plant": int(core.n_plant), "nz": int(core.nz),
            "single_steps_per_s": round(rate(one, steps, 1)),
            "batched_256_env_steps_per_s": round(rate(lambda: venv.step(a256), max(50, steps // 64), 256))}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="machine-readable output")
    ap.add_argument("--steps", type=int, default=5000, help="single-environment steps per task (default 5000)")
    ap.add_argument("--tasks", default=",".join(TASKS), help="comma-separated task ids (default every task)")
    args = ap.parse_args(argv)
    if args.steps < 1:
        ap.error(f"--steps must be >= 1, got {args.steps}")
    ids = [t for t in args.tasks.split(",") if t]
    if not ids:
        ap.error("--tasks names no task")
    rows = [measure(t, args.steps) for t in ids]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'task':26s} {'n_plant':>7s} {'nz':>4s} {'single /s':>10s} {'256 copies /s':>14s}")
    for r in rows:
        print(f"{r['task']:26s} {r['n_plant']:7d} {r['nz']:4d} {r['single_steps_per_s']:10d} "
              f"{r['batched_256_env_steps_per_s']:14d}")


if __name__ == "__main__":
    main()
