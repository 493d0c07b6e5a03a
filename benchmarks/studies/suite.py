"""The benchmark suite: learned against classical laws across the envelope (``flutter-bench run``).

A run is a grid.  A *condition* is (Mach, q̄ ratio, gust intensity, actuator); a *cell* is
one controller at one condition: ``episodes`` episodes of ``duration`` seconds, episode i
seeded ``seed + i`` at every condition, so that every controller meets the same gust records
(common random numbers).  The work is one task per controller and Mach number, one batch of
the evaluation engine (:mod:`flutter_env.evaluation.engine`) holding every q̄ ratio × gust intensity of
the grid and the coarse survival curve over the protocol's q̄ ladder side by side (and
recording the design condition's first episode for the figures), then the curve's refinement
(:func:`flutter_env.evaluation.runs.survival_curve`), with the small-signal boundary beside it.
The law is designed (bound) once per task, on the nominal environment, and frozen.

Each task's result is written atomically to ``DIR/cells/<id>.json`` as it finishes; a
rerun into the same DIR skips finished tasks, so an interrupted run resumes and loses
nothing.  ``results.json`` holds no timings, so the same command twice gives identical
files.  Per-episode outcomes (survival, time of failure, rms) of every cell are in
``results.json`` → ``episodes``, for paired comparisons on common records.

Schema of a row of ``results.csv`` / ``results.json["rows"]`` (one per controller ×
condition): see :data:`COLUMNS`.
"""

from __future__ import annotations

import csv
import functools
import io
import math
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from agents.certificate import certify
from agents.controllers.registry import make_controller
from agents.learners.threads import single_threaded
from agents.margins import command_loop, frequency_grid
from benchmarks.measure.evaluate import analyse_cell, closed_loop_boundary, is_linear_law, trim_core
from benchmarks.report.format import episode_key
from benchmarks.report.suite import write_report
from benchmarks.running.cells import read_cell, write_cell
from benchmarks.running.executors import local_executor
from benchmarks.studies.grid import (
    COLUMNS,
    MARGIN_COLUMNS,
    MAX_RUN_ENV_STEPS,
    SCHEMA_VERSION,
    Grid,
    validate_grid,
)
from benchmarks.studies.suite_tasks import SuiteTask, check_budget, task_cost, task_work, tasks
from flutter_env._validate import FlutterInputError, check_count
from flutter_env.evaluation.engine import FollowUp, run_batch
from flutter_env.evaluation.episodes import Cell, summarise
from flutter_env.evaluation.runs import DESIGN_CONDITION, PROTOCOL, ladder_cells, refine_ratios
from flutter_env.records.files import write_json, write_text
from flutter_env.wings import get_wing

DESIGN = DESIGN_CONDITION


# -- workers ------------------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def _controller(name: str, mach: float, wing: str):
    """The controller of a task, made once per worker process (an lqr-weighted design or a
    policy load is worth keeping between the tasks of one controller)."""

    return make_controller(name, get_wing(wing), mach, PROTOCOL)


def _grid_of(t: SuiteTask) -> Grid:
    return Grid(controllers=(t.controller,), machs=(t.mach,), actuator=t.actuator,
                boundary_episodes=t.boundary_episodes, boundary_duration=t.boundary_duration,
                boundary_step=t.boundary_step, wing=t.wing)


def run_law(t: SuiteTask) -> dict:
    """One controller at one Mach number, one engine batch: every cell of the grid and the
    coarse survival curve side by side, then the curve's refinement and the small-signal
    boundary (:func:`benchmarks.measure.evaluate.closed_loop_boundary`), the analytic keys of each cell
    (:func:`benchmarks.measure.evaluate.analyse_cell`), and at the design condition the first episode's
    time history and the linearised loop's continuous-equivalent eigenvalues."""

    ctrl = _controller(t.controller, t.mach, t.wing)
    wing = get_wing(t.wing)
    model = wing.model(t.mach)
    protocol = _grid_of(t).protocol
    fixed = {"actuator": t.actuator, **protocol.observation_kwargs(ctrl.observation)}
    kw = {"wing": t.wing, "mach": t.mach, "observation": ctrl.observation, "qbar_ratio": t.qbar_ratios[0], **fixed}
    core = trim_core(kw)
    bound = ctrl.for_env(core)
    cells = [Cell(r, s) for r in t.qbar_ratios for s in t.gust_intensities]
    ladder = ladder_cells(protocol, t.seed)
    design = [j for j, c in enumerate(cells) if c.qbar_ratio == DESIGN["qbar_ratio"] and c.gust_intensity ==
              t.gust_intensities[0]] if t.mach == DESIGN["mach"] else []
    # the curve's refinement joins the batch as soon as the ladder's episodes have ended
    fine = FollowUp(tuple(range(len(cells), len(cells) + len(ladder))), lambda done: ladder_cells(
        protocol, t.seed, refine_ratios(protocol, {e.cell.qbar_ratio: int(e.survived.sum()) for e in done})))
    eps, st = run_batch(bound, core.config, cells + ladder, t.episodes, t.duration, t.seed,
                        record=design[:1], bound=True, follow_up=fine)
    curve = eps[len(cells):]
    refined = sum(e.env_steps for e in curve[len(ladder):])
    boundary = closed_loop_boundary(ctrl, t.controller, wing, t.mach, fixed, t.seed, protocol,
                                    coarse={e.cell.qbar_ratio: int(e.survived.sum()) for e in curve}, bound=bound,
                                    refined_steps=refined)
    linear = is_linear_law(ctrl)
    rows, episodes = [], {}
    for c, ep in zip(cells, eps):
        ev = analyse_cell(ctrl, t.controller, model, bound, core, c.qbar_ratio, c.gust_intensity, PROTOCOL,
                          analytic_boundary=False)
        rows.append(_row(t, c, ev, summarise(ep).to_json(), linear))
        episodes[episode_key(t.controller, t.mach, c.qbar_ratio, c.gust_intensity)] = ep.to_json()
    res = {"id": t.id, "kind": t.kind, "controller": t.controller, "mach": t.mach, "rows": rows,
           "episodes": episodes, "boundary": {"controller": t.controller, "mach": t.mach, **boundary},
           "env_steps": st.env_steps}
    if design:
        c = cells[design[0]]
        h = _history(st.histories[design[0]], eps[design[0]])
        cert = certify(bound, core, core.condition(t.mach, c.qbar_ratio, c.gust_intensity))
        s = np.log(cert.eigenvalues[np.abs(cert.eigenvalues) > 1e-300].astype(complex)) / core.dt
        res["history"] = {**h, "mach": t.mach, "qbar_ratio": c.qbar_ratio, "gust": c.gust_intensity,
                          "continuous_equivalent_eigenvalues": [[float(v.real), float(v.imag)] for v in s]}
        res["nyquist"] = nyquist(core, core.condition(t.mach, c.qbar_ratio, c.gust_intensity), cert.controller)
    return res


def nyquist(core, cond, lin) -> dict:
    """The loop at the command L(e^{iω dt}) on the margins' frequency grid (ω rad/s, Re, Im), for
    the report's Nyquist plot."""

    loop = command_loop(core, cond, lin)
    w = frequency_grid(loop, 400)
    L = loop.response(w)
    return {"omega_rad_s": w.round(6).tolist(), "re": L.real.round(6).tolist(), "im": L.imag.round(6).tolist()}


def _history(h: dict, ep) -> dict:
    """The design condition's first episode (the cell's first gust record) over the protocol's
    history length, and whether it survived that long."""
    k = int(round(PROTOCOL.history_duration_s / h["dt"]))
    failed = not ep.survived[0] and ep.time_s[0] <= PROTOCOL.history_duration_s + 1e-9
    return {"history": {"dt": h["dt"], **{key: h[key][:k] for key in ("delta_rad", "tip_m", "w_g_m_s")}},
            "survived": not failed}


def _row(t: SuiteTask, c, ev: dict, td: dict, linear: bool) -> dict:
    """One row of :data:`COLUMNS` from a cell's analytic keys ``ev`` and its summary ``td``."""
    if linear:
        fd_d, fd_r = ev["rms_delta_deg_per_mps"], ev["rms_delta_rate_deg_s_per_mps"]
        cl_real, damping = ev["sampled_closed_loop_max_real"], ev["sampled_flutter_mode_damping"]
    else:
        fd_d, fd_r = ev["lin_rms_delta_deg_per_mps"], ev["lin_rms_delta_rate_deg_s_per_mps"]
        cl_real, damping = ev["closed_loop_max_real"], ev["flutter_mode_damping"]
    d, rr = td["td_rms_delta_deg_per_mps"], td["td_rms_delta_rate_deg_s_per_mps"]
    ok = d is not None and td["survival_rate"] == 1.0
    ad, ar = ev["allowable_delta_deg_per_mps"], ev["allowable_delta_rate_deg_s_per_mps"]
    pd, pr = ev["paper_allowable_delta_deg_per_mps"], ev["paper_allowable_delta_rate_deg_s_per_mps"]
    return {"id": t.id, "kind": "cell", "controller": t.controller, "mach": t.mach,
            "qbar_ratio": c.qbar_ratio, "qbar_pa": ev["design_qbar_pa"], "gust_intensity_m_s": c.gust_intensity,
            "actuator": t.actuator, **td,
            "fd_rms_delta_deg_per_mps": fd_d, "fd_rms_delta_rate_deg_s_per_mps": fd_r,
            "allowable_delta_deg_per_mps": ad, "allowable_delta_rate_deg_s_per_mps": ar,
            "within_allowable": bool(ok and d <= ad and rr <= ar),
            "within_paper_allowable": bool(ok and d <= pd and rr <= pr),
            "closed_loop_max_abs_eig": ev["closed_loop_max_abs_eig"], "closed_loop_max_real": _finite(cl_real),
            "flutter_mode_damping": damping, **{k: ev[k] for k in MARGIN_COLUMNS}}


def _finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


TASK_KINDS = {"law": run_law}


def run_task(t: SuiteTask) -> dict:
    """Run one task (a controller at a Mach number) and return its JSON-able result."""
    if t.kind not in TASK_KINDS:
        raise FlutterInputError(f"unknown task kind {t.kind!r}; valid: {', '.join(TASK_KINDS)}")

    with single_threaded():  # a result does not depend on the executor's threads
        return TASK_KINDS[t.kind](t)


# -- the run ------------------------------------------------------------------------------

class SuiteError(RuntimeError):
    """Some tasks failed; the others' cells are on disk."""


def _run_tasks(todo: list[SuiteTask], done: dict, cells_dir: Path, ex, progress: bool, started: float, tqdm) -> list:
    """Run the tasks not in ``done`` (filling it, writing each cell as it finishes) under one
    progress bar of env steps and a line per task; the failures as (task id, error)."""
    pending = sorted((t for t in todo if t.id not in done), key=task_cost, reverse=True)  # stable
    # the bar counts env steps of full-length episodes (a diverged episode finishes its share early)
    bar = tqdm(total=sum(map(task_work, todo)), initial=sum(task_work(t) for t in todo if t.id in done),
               desc="benchmark (env steps)", unit="step", unit_scale=True, disable=not progress)
    failed = []
    if progress:
        tqdm.write(f"benchmark: {len(pending)} tasks to run ({len(done)} already in {cells_dir}); a task is one law "
                   "at one Mach number: its grid cells, then its survival curve and margins")
    try:
        for t, r, err in ex.map(run_task, pending):
            if err is not None:
                failed.append((t.id, err))
            else:
                write_cell(cells_dir / f"{t.id}.json", r)
                done[t.id] = r
            if progress:
                tqdm.write(f"  [{len(done) + len(failed)}/{len(todo)}] {t.controller} at Mach {t.mach:g}: "
                           f"{'FAILED' if err else 'done'} ({time.perf_counter() - started:.0f} s into the run)")
            bar.set_postfix_str(f"{len(done)}/{len(todo)} tasks, last: {t.kind} {t.controller} M{t.mach:g}")
            bar.update(task_work(t))
    except KeyboardInterrupt as exc:
        bar.close()
        stop = KeyboardInterrupt(f"interrupted: {len(done)} of {len(todo)} tasks are kept in {cells_dir}; "
                                 "rerun the same command to resume")
        stop.signal = getattr(exc, "signal", None)
        raise stop from None
    bar.close()
    return failed


def run_suite(g: Grid, out: str | Path = "out/bench", jobs: int = 1, progress: bool = True,
              executor=None, max_env_steps: int = MAX_RUN_ENV_STEPS) -> dict:
    """Run (or resume) a grid; write cells, results.json, results.csv, report.md and figures.
    ``executor``: where the tasks run (:mod:`benchmarks.running.executors`; default: ``jobs`` local
    processes).  A task that fails does not stop the others: their cells are written, the
    failures are reported by task and :class:`SuiteError` is raised at the end; Ctrl-C stops at
    once and keeps every finished cell (rerun the same command to resume)."""
    from tqdm.auto import tqdm

    validate_grid(g)
    jobs = check_count("jobs", jobs, 1)
    todo = tasks(g)
    check_budget(todo, max_env_steps)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FlutterInputError(f"--out {out} is a file, not a folder")
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    done = {t.id: r for t in todo if (cells_dir / f"{t.id}.json").exists()
            for r in [read_cell(cells_dir / f"{t.id}.json", t.id)] if r is not None}
    started = time.perf_counter()
    failed = _run_tasks(todo, done, cells_dir, executor if executor is not None else local_executor(jobs), progress,
                        started, tqdm)
    if failed:
        lines = [f"  {tid}: {err.splitlines()[0]}" for tid, err in failed]
        raise SuiteError(f"{len(failed)} of {len(todo)} tasks failed ({len(done)} finished cells kept in "
                         f"{cells_dir}; fix the cause and rerun to finish):\n" + "\n".join(lines))
    if progress:
        tqdm.write(f"benchmark: every task done in {time.perf_counter() - started:.0f} s; writing results.json, "
                   "report.md and the figures")
    results = assemble(g, [done[t.id] for t in todo])
    write_json(out / "results.json", results)
    write_text(out / "results.csv", to_csv(results["rows"]))
    results["headline"] = write_report(results, out)
    return results


def assemble(g: Grid, parts: list[dict]) -> dict:
    """rows (cells joined with their controller × Mach boundary), per-episode data, the
    survival curves, histories, metadata."""
    bounds = {(p["controller"], p["mach"]): p["boundary"] for p in parts}
    rows, episodes = [], {}
    for p in parts:
        b = bounds.get((p["controller"], p["mach"]), {})
        for cell in p["rows"]:
            row = {k: cell.get(k) for k in COLUMNS}
            for k in ("survival_boundary_ratio", "survival_boundary_found", "survival_boundary_ceiling_ratio",
                      "small_signal_boundary_ratio", "robust_mil_boundary_ratio", "robust_disk_boundary_ratio",
                      "robust_mil_status", "robust_disk_status"):
                row[k] = b.get(k)
            rows.append(row)
        episodes.update(p["episodes"])
    histories = {p["controller"]: p["history"] for p in parts if p.get("history")}
    nyq = {p["controller"]: p["nyquist"] for p in parts if p.get("nyquist")}
    return {"schema_version": SCHEMA_VERSION, "grid": asdict(g), "protocol": g.protocol.to_json(),
            "records": {"seed": g.seed, "episodes": g.episodes,
                        "seed_range": g.protocol.seed_range(g.seed, g.episodes),
                        "boundary_seed_range": g.protocol.seed_range(g.seed + g.protocol.boundary_seed_offset,
                                                                     g.boundary_episodes)},
            "columns": COLUMNS, "rows": rows, "boundaries": [bounds[k] for k in sorted(bounds)],
            "histories": histories, "nyquist": nyq, "episodes": episodes,
            "env_steps": sum(p["env_steps"] for p in parts)}


def to_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(COLUMNS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]))
                    for k in COLUMNS})
    return buf.getvalue()


def default_jobs() -> int:
    return max(1, min(2, os.cpu_count() or 1))
