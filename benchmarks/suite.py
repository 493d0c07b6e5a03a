"""The benchmark suite: learned against LQR laws across the envelope (``flutter-bench run``).

A run is a grid of cells.  A *condition* is (Mach, q̄ ratio, gust intensity, actuator); a
*cell* is one controller at one condition: ``episodes`` episodes of ``duration`` seconds in
the batched twin, episode i seeded ``seed + i`` at every condition, so that every
controller meets the same gust records (common random numbers).  Besides the cells, one
*boundary* task per controller and Mach number finds the closed-loop flutter q̄ (analytic
for linear laws with fixed gains; linearised and empirical for learned ones), and one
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
import hashlib
import io
import json
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from flutter_env._validate import FlutterInputError, check_mach, check_positive

DEFAULT_CONTROLLERS = ("open-loop", "lqr-full", "lqr-partial", "lqr-weighted", "ppo-full", "ppo-partial")
DEFAULT_MACHS = (0.7, 0.9)
DEFAULT_RATIOS = (0.8, 1.0, 1.25, 1.5, 1.75, 2.0)
DEFAULT_GUSTS = (1.0, 1.83)
DESIGN = {"mach": 0.9, "qbar_ratio": 1.5, "gust": 1.0}
SCHEMA_VERSION = 1
LEARNED_CEILING = 3.0  # q̄ ratio: the empirical boundary search of learned laws stops here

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
    "allowable_delta_deg_per_mps": "paper-equivalent allowable rms δ (the paper's 6.57 × activity scale)",
    "allowable_rate_deg_s_per_mps": "paper-equivalent allowable rms δ̇ (656.60 × activity scale)",
    "within_allowable": "td rms δ and δ̇ both within the paper-equivalent allowables (and survival 100 %)",
    "within_paper_allowable": "td rms δ and δ̇ within the paper's own 6.57 deg and 656.60 deg/s",
    "peak_delta_deg": "largest |δ| (deg)",
    "peak_rate_deg_s": "largest |δ̇| (deg/s)",
    "limit_fraction": "fraction of steps at the position or rate limit",
    "mean_return": "mean episode return (default reward)",
    "closed_loop_max_abs_eig": "largest |μ| of the (linearised) sampled loop",
    "closed_loop_max_real": "its continuous equivalent ln|μ|/dt (1/s)",
    "flutter_mode_damping": "damping ratio of the flutter mode, linearised sampled loop",
    "cl_flutter_qbar_ratio": "closed-loop flutter q̄ ratio: analytic (linear laws) or empirical (learned); "
                             "blank where none was found below the search ceiling",
    "cl_flutter_found": "whether the boundary was found below the ceiling",
    "cl_flutter_ceiling_ratio": "the search ceiling (q̄ ratio): the boundary lies above it when not found",
    "cl_flutter_linearized_ratio": "linearised estimate of the boundary (learned laws; linear laws: same as analytic)",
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
    boundary_episodes: int = 8
    boundary_duration: float = 10.0
    wing: str = "newsom"

    @classmethod
    def quick(cls, **kw) -> "Grid":
        base = dict(machs=(0.9,), ratios=(1.0, 1.5, 2.0), gusts=(1.0,), episodes=6, duration=10.0,
                    boundary_episodes=4, boundary_duration=5.0)
        base.update(kw)
        return cls(**base)


def validate_grid(g: Grid) -> Grid:
    """Fail at once, before any cell runs: unknown controller, missing policy file, Mach ≥ 1,
    non-positive ratios or intensities."""
    from agents.policies import check_controller
    from flutter_env.wings import get_wing

    for c in g.controllers:
        check_controller(c)
    for m in g.machs:
        check_mach(m)
    for r in g.ratios:
        check_positive("qbar ratio", r)
    for s in g.gusts:
        check_positive("gust intensity", s, "m/s")
    if g.actuator not in ("limited", "ideal"):
        raise FlutterInputError(f"actuator must be 'limited' or 'ideal', got {g.actuator!r}")
    if g.episodes < 2:
        raise FlutterInputError(f"episodes must be >= 2 (confidence intervals), got {g.episodes}")
    check_positive("duration", g.duration, "s")
    get_wing(g.wing)
    return g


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
    for t in out:
        t.update(common)
        t["id"] = _task_id(**{k: v for k, v in t.items()})
    return out


# -- workers ------------------------------------------------------------------------------

_CACHE: dict = {}


def _controller(name: str, mach: float, wing: str):
    """(policy_for(venv), observation mode, linear law or None, learned policy or None), cached
    per process."""
    key = (name, mach, wing)
    if key in _CACHE:
        return _CACHE[key]
    from agents.lqr import design_law
    from agents.policies import LINEAR, load_policy
    from benchmarks.metrics import OBSERVATION_OF
    from flutter_env.wings import get_wing

    if name in LINEAR:
        law = design_law(name, get_wing(wing).model(mach), 1.5)

        def policy_for(venv, law=law):
            return law.bind(venv.observation_layout(), venv.position_limit)

        res = (policy_for, OBSERVATION_OF[name], law, None)
    else:
        pol = load_policy(name)

        def policy_for(venv, pol=pol):
            return pol

        res = (policy_for, pol.observation, None, pol)
    _CACHE[key] = res
    return res


def _env_kwargs(t: dict, obs: str, ratio: float | None = None, gust: float | None = None) -> dict:
    kw = {"wing": t["wing"], "mach": t["mach"], "observation": obs, "actuator": t["actuator"]}
    if ratio is not None:
        kw["qbar_ratio"] = ratio
    if gust is not None:
        kw["gust_intensity"] = gust
    return kw


def _finite(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def run_task(t: dict) -> dict:
    """Run one task (a cell, a boundary or a history) and return its JSON-able result."""
    import torch

    torch.set_num_threads(1)
    from gymnasium.utils import seeding

    from agents.certificate import certify, empirical_boundary, linearized_boundary, linearized_rms
    from benchmarks.metrics import run_episodes
    from flutter_env.envs.core import FlutterCore
    from flutter_env.gust import GustSpec
    from flutter_env.lqr import activity_scale, stability_interval
    from flutter_env.spectral import default_band, rms_eq17
    from flutter_env.wings import get_wing

    policy_for, obs, law, learned = _controller(t["controller"], t["mach"], t["wing"])
    model = get_wing(t["wing"]).model(t["mach"])
    qf = model.flutter().qbar
    res: dict = {"id": t["id"], "kind": t["kind"], "controller": t["controller"], "mach": t["mach"]}
    if t["kind"] == "boundary":
        if law is not None:
            if t["controller"] == "open-loop":
                res.update({"cl_flutter_qbar_ratio": 1.0, "cl_flutter_found": True, "cl_flutter_ceiling_ratio": None,
                            "method": "open-loop flutter"})
            else:
                si = stability_interval(model, law.gains, law.qbar)
                res.update({"cl_flutter_qbar_ratio": si.upper / qf if si.upper_found else None,
                            "cl_flutter_found": si.upper_found, "cl_flutter_ceiling_ratio": si.ceiling / qf,
                            "method": "analytic (continuous law, gains fixed)"})
            res["cl_flutter_linearized_ratio"] = res["cl_flutter_qbar_ratio"]
        else:
            kw = _env_kwargs(t, obs, gust=1.0)
            emp = empirical_boundary(policy_for, kw, t["boundary_episodes"], t["boundary_duration"],
                                     seed=t["seed"] + 50_000, hi=LEARNED_CEILING)
            core = FlutterCore(1, **kw, qbar_ratio=1.5)
            lin = linearized_boundary(learned, core, t["mach"])
            res.update({"cl_flutter_qbar_ratio": emp["qbar_ratio"] if emp["found"] else None,
                        "cl_flutter_found": emp["found"], "cl_flutter_ceiling_ratio": LEARNED_CEILING,
                        "empirical": emp, "linearized": lin,
                        "cl_flutter_linearized_ratio": lin["qbar_ratio"], "method": "empirical (bisection)"})
        return res
    kw = _env_kwargs(t, obs, t["qbar_ratio"], t["gust"])
    if t["kind"] == "history":
        r = run_episodes(policy_for, kw, 1, 10.0, t["seed"], record=5000)
        res.update({"qbar_ratio": t["qbar_ratio"], "gust": t["gust"], "history": r["history"],
                    "survived": r["survival_rate"] == 1.0})
        core = FlutterCore(1, **kw)
        core.reset_one(0, seeding.np_random(0)[0])
        bound = policy_for(core)
        cert = certify(bound, core)
        s = np.log(cert.eigenvalues[np.abs(cert.eigenvalues) > 1e-300].astype(complex)) / core.dt
        res["continuous_equivalent_eigenvalues"] = [[float(v.real), float(v.imag)] for v in s]
        return res
    # a cell
    scale = activity_scale(model)
    td = run_episodes(policy_for, kw, t["episodes"], t["duration"], t["seed"])
    core = FlutterCore(1, **kw)
    core.reset_one(0, seeding.np_random(0)[0])
    bound = policy_for(core)
    cert = certify(bound, core)
    lin = linearized_rms(core, core.cond[0], cert)
    fd_d, fd_r = lin["lin_rms_delta_deg_per_mps"], lin["lin_rms_delta_rate_deg_s_per_mps"]
    if law is not None:
        ss = model.state_space(t["qbar_ratio"] * qf)
        stable = np.linalg.eigvals(ss.A + ss.B @ law.gains).real.max() < 0
        if stable:
            band = default_band(model.structure.natural_frequencies)
            r = rms_eq17(ss, law.gains, ["delta", "delta_dot"], GustSpec("von_karman", ss.velocity, 1.0, band=band),
                         band)
            fd_d, fd_r = math.degrees(r["delta"]), math.degrees(r["delta_dot"])
        else:
            fd_d = fd_r = None
    d, rr = td["td_rms_delta_deg_per_mps"], td["td_rms_delta_rate_deg_s_per_mps"]
    ok = d is not None and td["survival_rate"] == 1.0
    res.update({
        "qbar_ratio": t["qbar_ratio"], "qbar_pa": t["qbar_ratio"] * qf, "gust_m_s": t["gust"],
        "actuator": t["actuator"],
        "episodes": t["episodes"], "duration_s": t["duration"], "survival_rate": td["survival_rate"],
        "td_rms_delta_deg_per_mps": d, "td_rms_delta_ci_low": _finite(td["td_rms_delta_deg_per_mps_ci95"][0]),
        "td_rms_delta_ci_high": _finite(td["td_rms_delta_deg_per_mps_ci95"][1]),
        "td_rms_rate_deg_s_per_mps": rr, "td_rms_rate_ci_low": _finite(td["td_rms_delta_rate_deg_s_per_mps_ci95"][0]),
        "td_rms_rate_ci_high": _finite(td["td_rms_delta_rate_deg_s_per_mps_ci95"][1]),
        "fd_rms_delta_deg_per_mps": fd_d, "fd_rms_rate_deg_s_per_mps": fd_r,
        "allowable_delta_deg_per_mps": scale.allowable_delta_deg,
        "allowable_rate_deg_s_per_mps": scale.allowable_rate_deg_s,
        "within_allowable": bool(ok and d <= scale.allowable_delta_deg and rr <= scale.allowable_rate_deg_s),
        "within_paper_allowable": bool(ok and d <= 6.57 and rr <= 656.60),
        "peak_delta_deg": td["peak_delta_deg"], "peak_rate_deg_s": td["peak_delta_rate_deg_s"],
        "limit_fraction": td["limit_fraction"], "mean_return": td["mean_return"],
        "closed_loop_max_abs_eig": cert.max_abs_eig, "closed_loop_max_real": _finite(cert.max_real),
        "flutter_mode_damping": cert.flutter_mode_damping})
    return res


# -- the run ------------------------------------------------------------------------------

def _write_json(path: Path, obj) -> None:
    from flutter_env.report import write_text

    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=float))


def run_suite(g: Grid, out: str | Path = "out/bench", jobs: int = 1, progress: bool = True) -> dict:
    """Run (or resume) a grid; write cells, results.json, results.csv, report.md and figures."""
    from tqdm.auto import tqdm

    validate_grid(g)
    out = Path(out)
    cells_dir = out / "cells"
    cells_dir.mkdir(parents=True, exist_ok=True)
    todo = tasks(g)
    done = {}
    for t in todo:
        p = cells_dir / f"{t['id']}.json"
        if p.is_file():
            try:
                done[t["id"]] = json.loads(p.read_text())
            except json.JSONDecodeError:
                p.unlink()
    pending = [t for t in todo if t["id"] not in done]
    bar = tqdm(total=len(todo), initial=len(done), desc="benchmark cells", disable=not progress)
    if jobs <= 1:
        for t in pending:
            r = run_task(t)
            _write_json(cells_dir / f"{t['id']}.json", r)
            done[t["id"]] = r
            bar.update()
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(max_workers=int(jobs), mp_context=mp.get_context("spawn")) as ex:
            futs = {ex.submit(run_task, t): t for t in pending}
            for f in as_completed(futs):
                t = futs[f]
                r = f.result()
                _write_json(cells_dir / f"{t['id']}.json", r)
                done[t["id"]] = r
                bar.update()
    bar.close()
    results = assemble(g, [done[t["id"]] for t in todo])
    _write_json(out / "results.json", results)
    from flutter_env.report import write_text

    write_text(out / "results.csv", to_csv(results["rows"]))
    from benchmarks.report import write_report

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
    return {"schema_version": SCHEMA_VERSION, "grid": asdict(g), "columns": COLUMNS, "rows": rows,
            "boundaries": [bounds[k] for k in sorted(bounds)], "histories": histories}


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
