"""The benchmark suite: learned against LQR laws across the envelope (``flutter-bench run``).

A run is a grid of cells.  A *condition* is (Mach, q̄ ratio, gust intensity, actuator); a
*cell* is one controller at one condition: ``episodes`` episodes of ``duration`` seconds in
the batched twin, episode i seeded ``seed + i`` at every condition, so that every
controller meets the same gust records (common random numbers).  Besides the cells, one
*boundary* task per controller and Mach number finds the closed-loop flutter q̄ with the
same method for every law (the survival boundary: survival's Wilson 95 % lower bound over
the boundary episodes at least the protocol's level), with the small-signal boundary beside
it (continuous loop for the LQR laws, linearised sampled loop for the others), and one
*history* task per controller records a time history on the common gust record at the
design condition (for the figures).

Each task's result is written atomically to ``DIR/cells/<id>.json`` as it finishes; a
rerun into the same DIR skips finished tasks, so an interrupted run resumes and loses
nothing.  ``results.json`` holds no timings, so the same command twice gives identical
files.

Schema of a row of ``results.csv`` / ``results.json["rows"]`` (one per controller ×
condition): see :data:`COLUMNS`.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import math
import os
import shutil
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from flutter_env import published
from flutter_env._validate import FlutterInputError, check_positive
from flutter_env.config import DEFAULT_DT
from flutter_env.evaluation import PROTOCOL
from flutter_env.files import write_text

DEFAULT_CONTROLLERS = ("open-loop", "lqr-full", "lqr-partial", "lqr-weighted", "lqg-sensors", "hinf-sensors",
                       "ppo-full", "ppo-partial-design", "ppo-partial", "sac-partial", "rppo-sensors")
DEFAULT_MACHS = (0.7, 0.9)
DEFAULT_RATIOS = (0.8, 1.0, 1.25, 1.5, 1.75, 2.0)
DEFAULT_GUSTS = (1.0, 1.83)
DESIGN = {"mach": 0.9, "qbar_ratio": published.DESIGN_MARGIN, "gust": 1.0}
SCHEMA_VERSION = 1

COLUMNS = {
    "controller": "controller name",
    "mach": "Mach number",
    "qbar_ratio": "dynamic pressure / open-loop flutter q̄ at that Mach",
    "qbar_pa": "dynamic pressure (Pa)",
    "gust_m_s": "rms gust intensity σ_w (m/s), von Kármán, L = 762 m",
    "actuator": "limited | ideal",
    "episodes": "episodes run (seeds seed .. seed + episodes - 1)",
    "duration_s": "episode length (s)",
    "survival_rate": "fraction of episodes without divergence",
    "td_rms_delta_deg_per_mps": "time-domain rms δ per unit gust over surviving episodes (deg per m/s)",
    "td_rms_delta_ci_low": "95 % confidence interval of the above, low",
    "td_rms_delta_ci_high": "95 % confidence interval, high",
    "td_rms_rate_deg_s_per_mps": "time-domain rms δ̇ per unit gust (deg/s per m/s)",
    "td_rms_rate_ci_low": "95 % confidence interval, low",
    "td_rms_rate_ci_high": "95 % confidence interval, high",
    "fd_rms_delta_deg_per_mps": "frequency-domain rms δ: Eq. 17 for linear laws (continuous law, ideal "
                                "actuator), the linearised sampled loop for learned ones",
    "fd_rms_rate_deg_s_per_mps": "frequency-domain rms δ̇, as above",
    "allowable_delta_deg_per_mps": ("paper-equivalent allowable rms δ (the paper's "
                                    f"{published.ALLOWABLE_RMS_DELTA_DEG:.2f} × activity scale)"),
    "allowable_rate_deg_s_per_mps": f"paper-equivalent allowable rms δ̇ ({published.ALLOWABLE_RMS_RATE_DEG_S:.2f} × "
                                    "activity scale)",
    "within_allowable": "td rms δ and δ̇ both within the paper-equivalent allowables (and survival 100 %)",
    "within_paper_allowable": (f"td rms δ and δ̇ within the paper's own {published.ALLOWABLE_RMS_DELTA_DEG:.2f} deg and "
                               f"{published.ALLOWABLE_RMS_RATE_DEG_S:.2f} deg/s"),
    "peak_delta_deg": "largest |δ| (deg)",
    "peak_rate_deg_s": "largest |δ̇| (deg/s)",
    "limit_fraction": "fraction of steps at the position or rate limit",
    "mean_return": "mean episode return (default reward)",
    "closed_loop_max_abs_eig": "largest |μ| of the (linearised) sampled loop",
    "closed_loop_max_real": "its continuous equivalent ln|μ|/dt (1/s)",
    "flutter_mode_damping": "damping ratio of the flutter mode, linearised sampled loop",
    "cl_flutter_qbar_ratio": "survival boundary, the same method for every law: the largest q̄ ratio whose "
                             "survival has a Wilson 95 % lower bound ≥ the protocol's level (blank: none found)",
    "cl_flutter_found": "whether the boundary was found below the ceiling",
    "cl_flutter_ceiling_ratio": "the search ceiling (q̄ ratio): the boundary lies above it when not found",
    "cl_flutter_linearized_ratio": "small-signal boundary, gains fixed, no limit active (LQR laws: continuous loop; "
                                   "others: linearised sampled loop)",
}


@dataclass(frozen=True)
class Grid:
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    machs: tuple[float, ...] = DEFAULT_MACHS
    ratios: tuple[float, ...] = DEFAULT_RATIOS
    gusts: tuple[float, ...] = DEFAULT_GUSTS
    actuator: str = "limited"
    episodes: int = 12
    duration: float = 20.0
    seed: int = 0
    boundary_episodes: int = PROTOCOL.boundary_episodes
    boundary_duration: float = PROTOCOL.boundary_duration_s
    wing: str = "newsom"

    @classmethod
    def quick(cls, **kw) -> "Grid":
        base = dict(machs=(0.9,), ratios=(1.0, 1.5, 2.0), gusts=(1.0,), episodes=6, duration=10.0,
                    boundary_episodes=4, boundary_duration=5.0)
        base.update(kw)
        return cls(**base)


def _int(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise FlutterInputError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def validate_grid(g: Grid) -> Grid:
    """Fail at once, before any cell runs: unknown controller, a policy file that is missing
    or does not load, Mach outside (0, 1), non-positive ratios, intensities or durations."""
    from agents.controllers.registry import check_controller, is_learned, make_controller
    from flutter_env.config import check_flight_mach
    from flutter_env.wings import get_wing

    if not g.controllers or not g.machs or not g.ratios or not g.gusts:
        raise FlutterInputError("the grid needs at least one controller, Mach number, q̄ ratio and gust intensity")
    for c in g.controllers:
        check_controller(c)
    for m in g.machs:
        check_flight_mach(m)
    for r in g.ratios:
        check_positive("qbar ratio", r)
    for s in g.gusts:
        check_positive("gust intensity", s, "m/s")
    if g.actuator not in ("limited", "ideal"):
        raise FlutterInputError(f"actuator must be 'limited' or 'ideal', got {g.actuator!r}")
    _int("episodes (>= 2 for confidence intervals)", g.episodes, 2)
    _int("boundary_episodes", g.boundary_episodes, 1)
    _int("seed", g.seed, 0)
    for name, v in (("duration", g.duration), ("boundary_duration", g.boundary_duration)):
        if check_positive(name, v, "s") < DEFAULT_DT:
            raise FlutterInputError(f"{name} must be at least one step ({DEFAULT_DT} s), got {v}")
    wing = get_wing(g.wing)
    for c in dict.fromkeys(g.controllers):
        if is_learned(c):  # load once: a damaged policy fails here, not in the middle of the run
            make_controller(c, wing, g.machs[0], PROTOCOL)
    return g


METRIC_VERSION = 3  # bump when a metric's code changes: every cell is then recomputed


def content_digest(g: Grid, controller: str) -> str:
    """What a task's result depends on besides its grid values: the controller's policy files
    (learned laws), the wing's parameters and the metrics' code version."""
    from agents.controllers.registry import policy_path
    from flutter_env.cache import key_of
    from flutter_env.wings import get_wing

    h = hashlib.sha256(f"metric {METRIC_VERSION}; wing {key_of(get_wing(g.wing).parameters())}".encode())
    p = policy_path(controller)
    if p is not None:
        folder = p if p.is_file() or (p / "policy.json").is_file() else next(
            (p / s for s in ("best", "final") if (p / s / "policy.json").is_file()), p)
        for f in sorted(folder.glob("*")) if folder.is_dir() else [folder]:
            if f.is_file():
                h.update(f.name.encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _task_id(kind: str, **kw) -> str:
    text = json.dumps({"kind": kind, **kw}, sort_keys=True)
    h = hashlib.sha256(text.encode()).hexdigest()[:12]
    name = "_".join(str(v).replace(":", "-").replace("/", "-") for v in kw.values())[:80]
    return f"{kind}_{name}_{h}"


def tasks(g: Grid) -> list[dict]:
    """Every task of a grid, in a fixed order."""
    out = []
    for c in g.controllers:
        for m in g.machs:
            out.append({"kind": "boundary", "controller": c, "mach": m})
    for c in g.controllers:
        out.append({"kind": "history", "controller": c, "mach": DESIGN["mach"] if DESIGN["mach"] in g.machs
                    else g.machs[0], "qbar_ratio": DESIGN["qbar_ratio"], "gust": g.gusts[0]})
    for c in g.controllers:
        for m in g.machs:
            for r in g.ratios:
                for s in g.gusts:
                    out.append({"kind": "cell", "controller": c, "mach": m, "qbar_ratio": r, "gust": s})
    common = {"actuator": g.actuator, "episodes": g.episodes, "duration": g.duration, "seed": g.seed,
              "boundary_episodes": g.boundary_episodes, "boundary_duration": g.boundary_duration, "wing": g.wing}
    digests = {c: content_digest(g, c) for c in dict.fromkeys(g.controllers)}
    for t in out:
        t.update(common)
        t["content"] = digests[t["controller"]]
        t["id"] = _task_id(**{k: v for k, v in t.items()})
    return out


# -- workers ------------------------------------------------------------------------------

@functools.lru_cache(maxsize=64)
def _controller(name: str, mach: float, wing: str):
    """The controller of a task, made once per worker process (an lqr-weighted design or a
    policy load is worth keeping between the cells of one controller)."""
    from agents.controllers.registry import make_controller
    from flutter_env.wings import get_wing

    return make_controller(name, get_wing(wing), mach, PROTOCOL)


def _env_kwargs(t: dict, ratio: float | None = None, gust: float | None = None) -> dict:
    kw = {"actuator": t["actuator"]}
    if ratio is not None:
        kw["qbar_ratio"] = ratio
    if gust is not None:
        kw["gust_intensity"] = gust
    return kw


def _finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def run_boundary(t: dict) -> dict:
    """The closed-loop flutter q̄ of one controller at one Mach number."""
    from benchmarks.evaluate import closed_loop_boundary
    from flutter_env.wings import get_wing

    ctrl = _controller(t["controller"], t["mach"], t["wing"])
    res = {"id": t["id"], "kind": t["kind"], "controller": t["controller"], "mach": t["mach"]}
    res.update(closed_loop_boundary(ctrl, t["controller"], get_wing(t["wing"]), t["mach"],
                                    _env_kwargs(t, gust=1.0), t["boundary_episodes"], t["boundary_duration"],
                                    t["seed"], PROTOCOL))
    return res


def run_history(t: dict) -> dict:
    """A time history of one controller on the common gust record at the design condition,
    and its linearised loop's continuous-equivalent eigenvalues (for the figures)."""
    from agents.certificate import certify
    from benchmarks.evaluate import trim_core
    from flutter_env.evaluation import run_episodes

    ctrl = _controller(t["controller"], t["mach"], t["wing"])
    kw = {"wing": t["wing"], "mach": t["mach"], "observation": ctrl.observation,
          **_env_kwargs(t, t["qbar_ratio"], t["gust"])}
    dur = PROTOCOL.history_duration_s
    r = run_episodes(ctrl, kw, 1, dur, t["seed"], record=int(round(dur / DEFAULT_DT)))
    res = {"id": t["id"], "kind": t["kind"], "controller": t["controller"], "mach": t["mach"],
           "qbar_ratio": t["qbar_ratio"], "gust": t["gust"], "history": r["history"],
           "survived": r["survival_rate"] == 1.0}
    core = trim_core(kw)
    cert = certify(ctrl.for_env(core), core)
    s = np.log(cert.eigenvalues[np.abs(cert.eigenvalues) > 1e-300].astype(complex)) / core.dt
    res["continuous_equivalent_eigenvalues"] = [[float(v.real), float(v.imag)] for v in s]
    return res


def run_cell(t: dict) -> dict:
    """One controller at one condition: :func:`benchmarks.evaluate.evaluate_cell`, as a row."""
    from agents.controllers.linear import LinearLaw
    from benchmarks.evaluate import evaluate_cell
    from flutter_env.wings import get_wing

    ctrl = _controller(t["controller"], t["mach"], t["wing"])
    wing = get_wing(t["wing"])
    ev = evaluate_cell(ctrl, t["controller"], wing, t["mach"], t["qbar_ratio"],
                       {"wing": t["wing"], **_env_kwargs(t, gust=t["gust"])}, t["episodes"], t["duration"], t["seed"],
                       protocol=PROTOCOL, analytic_boundary=False)
    linear = isinstance(ctrl, LinearLaw)
    if linear:
        fd_d, fd_r = ev["rms_delta_deg_per_mps"], ev["rms_delta_rate_deg_s_per_mps"]
        cl_real, damping = ev["sampled_closed_loop_max_real"], ev["sampled_flutter_mode_damping"]
    else:
        fd_d, fd_r = ev["lin_rms_delta_deg_per_mps"], ev["lin_rms_delta_rate_deg_s_per_mps"]
        cl_real, damping = ev["closed_loop_max_real"], ev["flutter_mode_damping"]
    d, rr = ev["td_rms_delta_deg_per_mps"], ev["td_rms_delta_rate_deg_s_per_mps"]
    ok = d is not None and ev["survival_rate"] == 1.0
    ad, ar = ev["allowable_delta_deg_per_mps"], ev["allowable_delta_rate_deg_s_per_mps"]
    pd, pr = ev["paper_allowable_delta_deg_per_mps"], ev["paper_allowable_delta_rate_deg_s_per_mps"]
    return {
        "id": t["id"], "kind": t["kind"], "controller": t["controller"], "mach": t["mach"],
        "qbar_ratio": t["qbar_ratio"], "qbar_pa": ev["design_qbar_pa"], "gust_m_s": t["gust"],
        "actuator": t["actuator"],
        "episodes": t["episodes"], "duration_s": t["duration"], "survival_rate": ev["survival_rate"],
        "td_rms_delta_deg_per_mps": d, "td_rms_delta_ci_low": _finite(ev["td_rms_delta_deg_per_mps_ci95"][0]),
        "td_rms_delta_ci_high": _finite(ev["td_rms_delta_deg_per_mps_ci95"][1]),
        "td_rms_rate_deg_s_per_mps": rr, "td_rms_rate_ci_low": _finite(ev["td_rms_delta_rate_deg_s_per_mps_ci95"][0]),
        "td_rms_rate_ci_high": _finite(ev["td_rms_delta_rate_deg_s_per_mps_ci95"][1]),
        "fd_rms_delta_deg_per_mps": fd_d, "fd_rms_rate_deg_s_per_mps": fd_r,
        "allowable_delta_deg_per_mps": ad, "allowable_rate_deg_s_per_mps": ar,
        "within_allowable": bool(ok and d <= ad and rr <= ar),
        "within_paper_allowable": bool(ok and d <= pd and rr <= pr),
        "peak_delta_deg": ev["peak_delta_deg"], "peak_rate_deg_s": ev["peak_delta_rate_deg_s"],
        "limit_fraction": ev["limit_fraction"], "mean_return": ev["mean_return"],
        "closed_loop_max_abs_eig": ev["closed_loop_max_abs_eig"], "closed_loop_max_real": _finite(cl_real),
        "flutter_mode_damping": damping}


TASK_KINDS = {"boundary": run_boundary, "history": run_history, "cell": run_cell}


def run_task(t: dict) -> dict:
    """Run one task (a cell, a boundary or a history) and return its JSON-able result."""
    if t["kind"] not in TASK_KINDS:
        raise FlutterInputError(f"unknown task kind {t['kind']!r}; valid: {', '.join(TASK_KINDS)}")
    return TASK_KINDS[t["kind"]](t)


# -- the run ------------------------------------------------------------------------------

def finite_or_null(obj):
    """A copy of a JSON-able structure with non-finite floats as None (JSON has no NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_null(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return finite_or_null(obj.item())
    return obj


def _write_json(path: Path, obj) -> None:
    write_text(path, json.dumps(finite_or_null(obj), indent=2, sort_keys=True, allow_nan=False))


def _checksum(result: dict) -> str:
    return hashlib.sha256(json.dumps(result, sort_keys=True, allow_nan=False).encode()).hexdigest()


def write_cell(path: Path, result: dict) -> None:
    """A task's result with the checksum of its canonical JSON."""
    r = finite_or_null(result)
    _write_json(path, {"checksum": _checksum(r), "result": r})


def read_cell(path: Path, task_id: str) -> dict | None:
    """A stored result, or None where the file is unreadable, altered or another task's; a bad
    file is moved aside to ``cells/.damaged/`` (the task is then run again)."""
    try:
        data = json.loads(path.read_text())
        r = data["result"]
        if data["checksum"] != _checksum(r) or r.get("id") != task_id:
            raise ValueError("checksum or task id differs")
        return r
    except (OSError, ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError) as exc:
        bad = path.parent / ".damaged"
        bad.mkdir(exist_ok=True)
        target = bad / f"{path.name}.{os.getpid()}.{len(list(bad.iterdir()))}"
        try:
            os.replace(path, target)
        except OSError:
            shutil.rmtree(path, ignore_errors=True)
        print(f"warning: cell {path.name} unreadable ({type(exc).__name__}); moved to {target}, recomputing",
              file=sys.stderr)
        return None


class SuiteError(RuntimeError):
    """Some tasks failed; the others' cells are on disk."""


def run_suite(g: Grid, out: str | Path = "out/bench", jobs: int = 1, progress: bool = True,
              executor=None) -> dict:
    """Run (or resume) a grid; write cells, results.json, results.csv, report.md and figures.
    ``executor``: where the tasks run (:mod:`benchmarks.executors`; default: ``jobs`` local
    processes).  A task that fails does not stop the others: their cells are written, the
    failures are reported by task and :class:`SuiteError` is raised at the end; Ctrl-C stops at
    once and keeps every finished cell (rerun the same command to resume)."""
    from tqdm.auto import tqdm

    from benchmarks.executors import local_executor
    from benchmarks.suite_report import write_report

    validate_grid(g)
    jobs = _int("jobs", jobs, 1)
    out = Path(out)
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    todo = tasks(g)
    done = {}
    for t in todo:
        p = cells_dir / f"{t['id']}.json"
        if p.exists():
            r = read_cell(p, t["id"])
            if r is not None:
                done[t["id"]] = r
    pending = [t for t in todo if t["id"] not in done]
    bar = tqdm(total=len(todo), initial=len(done), desc="benchmark cells", disable=not progress)
    ex = executor if executor is not None else local_executor(jobs)
    failed = []
    try:
        for t, r, err in ex.map(run_task, pending):
            if err is not None:
                failed.append((t["id"], err))
            else:
                write_cell(cells_dir / f"{t['id']}.json", r)
                done[t["id"]] = r
            bar.update()
    except KeyboardInterrupt:
        bar.close()
        raise KeyboardInterrupt(f"interrupted: {len(done)} of {len(todo)} tasks are kept in {cells_dir}; "
                                "rerun the same command to resume") from None
    bar.close()
    if failed:
        lines = [f"  {tid}: {err.splitlines()[0]}" for tid, err in failed]
        raise SuiteError(f"{len(failed)} of {len(todo)} tasks failed ({len(done)} finished cells kept in "
                         f"{cells_dir}; fix the cause and rerun to finish):\n" + "\n".join(lines))
    results = assemble(g, [done[t["id"]] for t in todo])
    _write_json(out / "results.json", results)
    write_text(out / "results.csv", to_csv(results["rows"]))
    results["headline"] = write_report(results, out)
    return results


def assemble(g: Grid, parts: list[dict]) -> dict:
    """rows (cells joined with their controller × Mach boundary), histories, metadata."""
    bounds = {(p["controller"], p["mach"]): p for p in parts if p["kind"] == "boundary"}
    rows = []
    for p in parts:
        if p["kind"] != "cell":
            continue
        b = bounds.get((p["controller"], p["mach"]), {})
        row = {k: p.get(k) for k in COLUMNS}
        for k in ("cl_flutter_qbar_ratio", "cl_flutter_found", "cl_flutter_ceiling_ratio",
                  "cl_flutter_linearized_ratio"):
            row[k] = b.get(k)
        rows.append(row)
    histories = {p["controller"]: {k: p[k] for k in ("history", "survived", "continuous_equivalent_eigenvalues",
                                                      "mach", "qbar_ratio", "gust")}
                 for p in parts if p["kind"] == "history"}
    return {"schema_version": SCHEMA_VERSION, "grid": asdict(g), "protocol": PROTOCOL.to_json(), "columns": COLUMNS,
            "rows": rows, "boundaries": [bounds[k] for k in sorted(bounds)], "histories": histories}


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
