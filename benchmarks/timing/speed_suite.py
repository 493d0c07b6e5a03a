"""Speed of the evaluation engine against the per-cell path it replaced, in one run.

    python -m benchmarks.timing.speed_suite [--quick | --full] [--old] [--small] [--laws [--floor RUN]] [--no-suite]
                                     [--jobs J] [--json]

Prints, measured in this process on this machine:

1. the twin's own throughput: N = 256 copies at 0.8 × q̄_F with a zero action
   (``FlutterCore.step`` alone: env steps per second);
2. ``flutter-bench run`` on the engine (``--quick``: the quick grid; default and ``--full``:
   the default grid with the protocol's counts), its wall time and env steps per second of
   wall time, and the ratio of the latter to (1);
3. with ``--old``, the same grid with the *old counts* (12 × 20 s cells, 16 × 10 s boundary
   probes; quick: 6 × 10 s, 4 × 5 s) on the engine and on the per-cell path
   (:func:`reference_cell`: one ``FlutterVecEnv`` of the cell's episodes stepped with the law's
   ``predict``, the boundary by bisection with one such cell per probe), both timed here;
4. with ``--laws``, each law's ``predict`` in µs a copy-step over 4096 copies beside the twin's
   own (:func:`time_laws`): the floor a task's env steps cost, law by law; with ``--floor RUN``
   that floor summed over a finished run's tasks (:func:`floor_of`);
5. with ``--small``, training's periodic evaluation (16 × 20 s of ``ppo-partial-design`` at the design point)
   and a sweep's test-split evaluation (``lqr-partial`` on the split's 8 conditions, 100 × 20 s each) on the
   engine and on the per-cell path.

The per-cell path lives here, not in the library: it is the reference the engine is tested
against (``tests/evaluation/test_engine.py``) and the baseline it is timed against.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from agents.controllers.registry import make_controller
from benchmarks.measure.split import evaluate_on_split, load_split
from benchmarks.studies.grid import Grid
from benchmarks.studies.suite import default_jobs, run_suite
from benchmarks.timing._timing import print_results
from flutter_env.config import DEFAULT_DT
from flutter_env.envs.core import FlutterCore
from flutter_env.envs.sb3 import FlutterVecEnv
from flutter_env.evaluation.engine import bind_policy
from flutter_env.evaluation.runs import PROTOCOL, bisect_boundary, run_episodes, wilson_interval
from flutter_env.records.files import read_json
from flutter_env.wings import get_wing


def reference_cell(policy, env_kwargs: dict, episodes: int, duration: float, seed: int) -> dict:
    """The per-cell path: ``episodes`` copies of the stable-baselines3 twin seeded ``seed + i``,
    stepped with ``predict`` until ``duration``; survival and the rms of the survivors' rms δ, δ̇
    per m/s of gust (deg, deg/s), as the evaluation ran before the engine."""

    n = int(episodes)
    steps = int(round(duration / float(env_kwargs.get("dt", DEFAULT_DT))))
    venv = FlutterVecEnv(n, seed=int(seed), max_episode_steps=steps + 1, **env_kwargs)
    obs = venv.reset()
    pol = bind_policy(policy, venv)
    core = venv.core
    gust_intensity = core.gust_intensity if core.gust_intensity > 0 else 1.0
    alive = np.ones(n, dtype=bool)
    sq = np.zeros((2, n))
    counted = np.zeros(n)
    state, starts = None, np.ones(n, dtype=bool)
    for _ in range(steps):
        action, state = pol.predict(obs, state=state, episode_start=starts, deterministic=True)
        obs, _, done, _ = venv.step(np.asarray(action, dtype=np.float32).reshape(n, 1))
        starts = done
        term = done & alive
        live = alive & ~term
        sq += np.where(live, np.stack([core.delta, core.delta_rate]) ** 2, 0.0)
        counted += live
        alive &= ~term
    per = np.sqrt(sq[:, alive] / np.maximum(counted[alive], 1)) * (180 / math.pi) / gust_intensity
    return {"survival_rate": float(alive.mean()),
            "td_rms_delta_deg_per_mps": float(np.sqrt(np.mean(per[0] ** 2))) if alive.any() else None,
            "td_rms_delta_rate_deg_s_per_mps": float(np.sqrt(np.mean(per[1] ** 2))) if alive.any() else None,
            "env_steps": int(counted.sum() + (~alive).sum())}


def reference_boundary(policy, env_kwargs: dict, episodes: int, duration: float, seed: int, lo: float = 0.5,
                       hi: float = 3.0, tol: float = 0.02, level: float = 0.5) -> float | None:
    """The old survival boundary: bisection in q̄ ratio, one :func:`reference_cell` per probe."""

    def ok(r):
        s = reference_cell(policy, {**env_kwargs, "qbar_ratio": r}, episodes, duration, seed)["survival_rate"]
        return wilson_interval(int(round(s * episodes)), episodes)[0] >= level

    return bisect_boundary(ok, lo, hi, tol, "survival")["qbar_ratio"]


def twin_throughput(n: int = 256, steps: int = 4000) -> float:
    """Env steps per second of ``FlutterCore.step`` alone, N copies, zero action, 0.8 × q̄_F."""
    from gymnasium.utils import seeding

    core = FlutterCore(n, qbar_ratio=0.8)
    for i in range(n):
        core.reset_one(i, seeding.np_random(i)[0])
    a = np.zeros(n)
    core.step(a)
    t = time.perf_counter()
    for _ in range(steps):
        core.step(a)
    return n * steps / (time.perf_counter() - t)


def time_laws(controllers, n: int = 4096, steps: int = 40) -> dict:
    """Per law: µs a copy-step of its ``predict`` over ``n`` copies at the design point (the
    law's share of the engine's step), beside the twin's own µs a copy-step at the same ``n``
    (:func:`twin_throughput`): what a task of the suite costs at least, per env step."""
    from gymnasium.utils import seeding

    wing = get_wing("newsom")
    out = {f"twin_N{n}_us_per_copy_step": 1e6 / twin_throughput(n, steps=400)}
    for c in controllers:
        law = make_controller(c, wing, 0.9)
        core = FlutterCore(n, qbar_ratio=PROTOCOL.design_margin, observation=law.observation,
                           **PROTOCOL.observation_kwargs(law.observation))
        for i in range(n):
            core.reset_one(i, seeding.np_random(i)[0])
        pol = bind_policy(law, core)
        obs, starts = core.observe(), np.zeros(n, dtype=bool)
        _, state = pol.predict(obs, state=None, episode_start=np.ones(n, dtype=bool), deterministic=True)
        t = time.perf_counter()
        for _ in range(steps):
            _, state = pol.predict(obs, state=state, episode_start=starts, deterministic=True)
        out[f"predict_{c}_us_per_copy_step"] = (time.perf_counter() - t) / steps / n * 1e6
    return out


def floor_of(run: Path, costs: dict) -> dict:
    """The least CPU time a finished run's env steps cost on this machine: Σ over its tasks of
    the task's env steps × (the twin's + its law's µs a copy-step over 4096 copies, from
    :func:`time_laws`), and that over the run's jobs as a wall time."""
    twin = next(v for k, v in costs.items() if k.startswith("twin_N") and k.endswith("_us_per_copy_step"))
    cpu = 0.0
    for f in sorted((run / "cells").glob("*.json")):
        r = read_json(f)["result"]
        cpu += r["env_steps"] * (twin + costs[f"predict_{r['controller']}_us_per_copy_step"]) * 1e-6
    return {"floor_cpu_s": cpu}


def _suite_env_steps(out: Path) -> int:
    """Env steps a finished suite run took (``results.json`` → ``env_steps``: every batch's)."""
    return int(read_json(out / "results.json")["env_steps"])


def time_suite(grid, jobs: int) -> dict:
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        run_suite(grid, Path(d) / "bench", jobs=jobs, progress=False)
        wall = time.perf_counter() - t
        steps = _suite_env_steps(Path(d) / "bench")
    return {"wall_s": wall, "env_steps": steps, "env_steps_per_s": steps / wall}


def time_old_path(grid) -> dict:
    """The per-cell path over a grid, serially (cells and bisected boundaries)."""

    wing = get_wing(grid.wing)
    t = time.perf_counter()
    steps = 0
    for c in grid.controllers:
        for m in grid.machs:
            law = make_controller(c, wing, m)
            kw = {"wing": grid.wing, "mach": m, "observation": law.observation, "actuator": grid.actuator}
            for r in grid.qbar_ratios:
                for s in grid.gust_intensities:
                    steps += reference_cell(law, {**kw, "qbar_ratio": r, "gust_intensity": s}, grid.episodes,
                                            grid.duration, grid.seed)["env_steps"]
            reference_boundary(law, kw, grid.boundary_episodes, grid.boundary_duration,
                               grid.seed + PROTOCOL.boundary_seed_offset)
    wall = time.perf_counter() - t
    return {"wall_s": wall, "cell_env_steps": steps}


def time_small_evaluations() -> dict:
    """Training's periodic evaluation and a sweep's test-split evaluation, engine vs per-cell."""

    p = PROTOCOL
    law = make_controller("ppo-partial-design", get_wing("newsom"), 0.9)
    kw = {"observation": law.observation, "mach": 0.9, "qbar_ratio": p.design_margin}
    n, d, s = p.training_eval_episodes, p.training_eval_duration_s, p.training_eval_seed
    run_episodes(law, kw, 2, 0.1, s)  # warm both paths (model, torch) before timing
    reference_cell(law, kw, 2, 0.1, s)
    t = time.perf_counter()
    run_episodes(law, kw, n, d, s)
    eng = time.perf_counter() - t
    t = time.perf_counter()
    reference_cell(law, kw, n, d, s)
    old = time.perf_counter() - t
    split = load_split()
    evaluate_on_split("lqr-partial", "partial", split, episodes=1, duration=0.1)  # warm every Mach's model
    t = time.perf_counter()
    evaluate_on_split("lqr-partial", "partial", split)
    s_eng = time.perf_counter() - t
    t = time.perf_counter()
    for c in split.conditions:
        lq = make_controller("lqr-partial", get_wing("newsom"), c.env.mach)
        reference_cell(lq, c.env_kwargs("partial"), split.episodes, split.duration_s, split.seed)
    s_old = time.perf_counter() - t
    return {"training_eval_engine_s": eng, "training_eval_per_cell_s": old, "training_eval_speedup": old / eng,
            "split_eval_engine_s": s_eng, "split_eval_per_cell_s": s_old, "split_eval_speedup": s_old / s_eng}


def main() -> None:
    import torch
    from threadpoolctl import threadpool_limits

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the quick grid (default: the default grid)")
    ap.add_argument("--full", action="store_true", help="the default grid (the default)")
    ap.add_argument("--old", action="store_true", help="also the old counts on the engine and the per-cell path")
    ap.add_argument("--small", action="store_true", help="also training's and the split's evaluations")
    ap.add_argument("--laws", action="store_true", help="also each law's predict cost per copy-step (N = 4096)")
    ap.add_argument("--no-suite", action="store_true", help="skip the suite run itself")
    ap.add_argument("--floor", metavar="RUN", help="with --laws: the CPU time a finished run folder's env steps "
                                                   "cost at least (its cells' steps × the twin's + law's cost)")
    ap.add_argument("--jobs", type=int, default=default_jobs())
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(1)
    res: dict = {}
    with threadpool_limits(1):
        res["twin_N256_zero_action_env_steps_per_s"] = twin_throughput()
    grid = Grid.quick() if args.quick else Grid()
    if args.laws:
        with threadpool_limits(1):
            res.update(time_laws(grid.controllers))
        if args.floor:
            res.update(floor_of(Path(args.floor), res))
            res["floor_wall_s_on_jobs"] = res["floor_cpu_s"] / args.jobs
    if not args.no_suite:
        r = time_suite(grid, args.jobs)
        res.update({f"suite_{k}": v for k, v in r.items()})
        res["suite_over_twin"] = r["env_steps_per_s"] / res["twin_N256_zero_action_env_steps_per_s"]
    if args.old:
        old = (Grid.quick(episodes=6, duration=10.0, boundary_episodes=4, boundary_duration=5.0, boundary_step=0.1)
               if args.quick else Grid(episodes=12, duration=20.0, boundary_episodes=16, boundary_duration=10.0))
        r2 = time_suite(old, args.jobs)
        res.update({f"old_counts_engine_{k}": v for k, v in r2.items()})
        with threadpool_limits(1):
            res.update({f"old_counts_per_cell_serial_{k}": v for k, v in time_old_path(old).items()})
    if args.small:
        with threadpool_limits(1):
            res.update(time_small_evaluations())
    print_results(res, args.json)


if __name__ == "__main__":
    main()
