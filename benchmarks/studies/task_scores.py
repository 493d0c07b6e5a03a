"""Reference scores of the registered tasks (``flutter-bench tasks``).

Each task (:mod:`flutter_env.tasks`) is run as registered — its time limit (10 s), its draws per
episode (the envelope task's Mach number, q̄ ratio and faults) — by ``episodes`` copies of its
batched twin, copy i seeded ``seed + i`` (the protocol's reporting records), one episode each.
A law is designed once at the task's nominal condition (its wing's design condition,
:func:`flutter_env.tasks.design_condition`) and frozen.  Per law: survival (share of episodes that
reach the time limit, with its Wilson 95 % interval over the records), rms δ (deg per m/s of
gust: the quadratic mean over the surviving episodes of each one's rms, as the engine's cells;
σ_w = 1 m/s), and the mean return (the environment's reward),
every failure counted.  ``random`` draws actions uniformly in [-1, 1] (its own generator, seeded).

Writes ``tasks.json`` and ``tasks.md`` to ``--out`` (the shipped ones: ``results/tasks/``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from agents.controllers.registry import check_controller, make_controller
from benchmarks.cli.args import duration_arg, int_at_least
from benchmarks.measure.statistics import holm, mcnemar_exact
from benchmarks.report.task_scores import tasks_report
from flutter_env._validate import FlutterInputError, check_range
from flutter_env.arguments import DEFAULT_DT
from flutter_env.envs.vector import FlutterVectorEnv
from flutter_env.evaluation.engine import bind_policy
from flutter_env.evaluation.runs import DESIGN_CONDITION, PROTOCOL, wilson_interval
from flutter_env.records.files import write_study
from flutter_env.records.summaries import flutter_summary
from flutter_env.tasks import TASKS, design_condition, task, task_wing

#: the longest episode ``--duration`` accepts (s): the reporting horizon's ten times
MAX_DURATION_S = 600.0
#: the laws every task is scored with (a law that cannot act on a task's wing is reported as such)
LAWS = ("random", "open-loop", "lqr-partial", "lqr-full", "h2-gust", "lqg-sensors", "lqg-gust", "hinf-sensors")
CLASSICAL = tuple(n for n in LAWS if n not in ("random", "open-loop"))
#: the shipped learned law of the paper wing's tasks (on the -v1 plants: the same policy, trained on
#: the one-lag plant and not retrained; the classical laws are designed on each task's own plant)
LEARNED = {f"FlutterPaper{t}-v{v}": "ppo-partial" for t in ("Wing", "Envelope") for v in (0, 1)}


class RandomLaw:
    """Uniform actions in [-1, 1] from a seeded generator (the random reference)."""

    observation = "partial"

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        n = np.atleast_2d(observation).shape[0]
        return self.rng.uniform(-1.0, 1.0, (n, 1)).astype(np.float32), None


def check_duration(duration: float | None) -> float | None:
    """An episode length (s) in (0, :data:`MAX_DURATION_S`]; None (the task's own time limit) as is."""
    return None if duration is None else check_range("duration", duration, 0.0, MAX_DURATION_S, low_open=True)


def nominal_mach(wing) -> float:
    """The Mach number a law is designed at for a task on ``wing``: its wing's design condition
    (:func:`flutter_env.tasks.design_condition`; the design point's 0.9 for the paper's wing)."""
    return float(design_condition(wing).get("mach", DESIGN_CONDITION["mach"]))


def score(policy, task_id: str, observation: str, episodes: int = 100, seed: int = PROTOCOL.reporting_seed,
          duration: float | None = None) -> dict:
    """Survival, rms δ and mean return of ``policy`` (a controller, unbound) on a task (module
    docstring); ``duration`` (s) replaces the task's time limit (``round(duration / dt)`` steps)."""
    kw = {**task(task_id).kwargs, "observation": observation, **PROTOCOL.observation_kwargs(observation)}
    duration = check_duration(duration)
    if duration is not None:
        kw["max_episode_steps"] = max(1, round(duration / kw.get("dt", DEFAULT_DT)))
    env = FlutterVectorEnv(episodes, **kw)
    law = bind_policy(policy, env.core)
    obs, _ = env.reset(seed=int(seed))
    n, limit = env.num_envs, env.core.max_steps
    alive = np.ones(n, dtype=bool)
    survived = np.zeros(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    sq = np.zeros(n)
    ret = np.zeros(n)
    state = None
    for _ in range(limit):
        act, state = law.predict(obs, state, deterministic=True)
        obs, r, term, trunc, info = env.step(act)
        ended = alive & (term | trunc)
        sq[alive] += info["delta"][alive] ** 2  # δ_{k+1} of the step (before a copy's reset)
        ret[alive] += r[alive]
        steps[alive] += 1
        survived |= ended & trunc & ~term
        alive &= ~ended
        if not alive.any():
            break
    survived |= alive  # none left alive at the limit (the time limit truncates), kept for safety
    k = int(survived.sum())
    rms = np.degrees(np.sqrt(sq[survived] / steps[survived])) if k else np.array([])
    lo, hi = wilson_interval(k, n)
    return {"episodes": n, "seed": int(seed), "survived": k, "survival_rate": k / n, "survival_ci95": [lo, hi],
            "episode_survived": survived.astype(int).tolist(),
            "rms_delta_deg_per_mps": float(np.sqrt(np.mean(rms**2))) if k else None,
            "mean_return": float(ret.mean()), "mean_length_s": float(steps.mean() * env.core.dt)}


def task_scores(task_id: str, laws=LAWS, learned: str | None = None, episodes: int = 100,
                duration: float | None = None) -> dict:
    """Every law's :func:`score` on a task and its open-loop flutter point."""
    duration = check_duration(duration)  # before the laws' loop, which reports a law's bad input as such
    t = task(task_id)
    wing = task_wing(task_id)
    mach = nominal_mach(wing)
    fp = wing.model(mach).flutter()
    rows = {}
    for name in list(laws) + ([learned] if learned else []):
        t0 = time.perf_counter()
        try:
            law = RandomLaw(PROTOCOL.reporting_seed) if name == "random" else make_controller(name, wing, mach)
            rows[name] = score(law, task_id, law.observation, episodes, duration=duration)
        except FlutterInputError as exc:
            rows[name] = {"not_applicable": str(exc)}
        rows[name]["wall_s"] = round(time.perf_counter() - t0, 2)
    pk = flutter_summary(wing, mach, method="pk")  # the tables themselves, without the plant's rational fit
    top = best(rows, CLASSICAL)
    return {"id": task_id, "tier": t.tier, "summary": t.summary, "kwargs": t.kwargs, "version": t.version,
            "design_condition": design_condition(wing) or {"mach": 0.9, "qbar_ratio": PROTOCOL.design_margin},
            "flutter": {"mach": mach, "qbar_pa": fp.qbar, "velocity_m_s": fp.velocity, "omega_rad_s": fp.omega,
                        "frequency_hz": fp.omega / (2 * math.pi), "k_reduced": fp.k_reduced,
                        "pk_qbar_pa": float(pk["qbar_pa"]), "pk_frequency_hz": float(pk["frequency_hz"]),
                        "fit_qbar_error": float(fp.qbar / pk["qbar_pa"] - 1.0),
                        "fit_frequency_error": float(fp.omega / (2 * math.pi) / pk["frequency_hz"] - 1.0)},
            "laws": rows, "best_classical": top, "learned": learned, "paired": paired(rows, top)}


def paired(rows: dict, reference: str | None) -> dict:
    """Each law against ``reference`` (the best classical law) on the same records: exact
    McNemar on survival (episodes only this one / only the reference survives), Holm-corrected
    over the task's comparisons; a difference where the corrected p < 0.05, a tie otherwise."""
    if reference is None:
        return {}
    ref = np.asarray(rows[reference]["episode_survived"], dtype=bool)
    names = [n for n, r in rows.items() if n != reference and "episode_survived" in r]
    tests = {n: mcnemar_exact(np.asarray(rows[n]["episode_survived"], dtype=bool), ref) for n in names}
    for n, p in zip(names, holm([tests[n]["p_value"] for n in names])):
        tests[n]["p_holm"] = p
        tests[n]["verdict"] = "tie" if p >= 0.05 else ("survives more" if tests[n]["difference"] > 0 else
                                                       "survives less")
    return tests


def best(rows: dict, names) -> str | None:
    """The law of ``names`` with the most survivors, then the lowest rms δ."""
    ok = [n for n in names if n in rows and "survived" in rows[n]]
    if not ok:
        return None
    return min(ok, key=lambda n: (-rows[n]["survived"], rows[n]["rms_delta_deg_per_mps"] or math.inf))


def run(ids, episodes: int = 100, learned: dict | None = None, out: str | Path = "out/tasks",
        command: str = "flutter-bench tasks", progress: bool = True, duration: float | None = None) -> dict:
    """Every task's :func:`task_scores`, written to ``out`` (module docstring)."""
    from tqdm import tqdm

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise FlutterInputError(f"--episodes must be an integer >= 1, got {episodes!r}")
    ids = [task(t).id for t in ids]
    if not ids:
        raise FlutterInputError("--tasks needs at least one task id, got none; leave it out for every task")
    if len(set(ids)) != len(ids):
        raise FlutterInputError(f"--tasks lists a task twice: {', '.join(ids)}")
    chosen = {**LEARNED, **{task(k).id: check_controller(v) for k, v in (learned or {}).items()}}
    res = {"episodes": episodes, "seed": PROTOCOL.reporting_seed, "tasks": [], "command": command,
           **({} if duration is None else {"duration_s": float(duration)})}
    for tid in tqdm(ids, desc="tasks", unit="task", disable=not progress):
        res["tasks"].append(task_scores(tid, learned=chosen.get(tid), episodes=episodes, duration=duration))
    out = Path(out)
    write_study(out, "tasks", res, tasks_report(res), default=float)
    return res


def parse_learned(items) -> dict:
    """``ID=POLICY`` items as {task id: controller name}."""
    out = {}
    for item in items or ():
        tid, sep, pol = item.partition("=")
        if not sep:
            raise FlutterInputError(f"--learned needs ID=POLICY, got {item!r}")
        out[tid] = pol
    return out


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--tasks", default=",".join(TASKS), help="comma-separated task ids (default: every task)")
    ap.add_argument("--episodes", type=int_at_least("episodes", 1), default=100,
                    help="episodes a law (integer >= 1; default 100)")
    ap.add_argument("--learned", action="append", default=[], metavar="ID=POLICY",
                    help="the learned law of a task (a registered name or ppo:PATH); the paper wing's tasks default "
                         "to ppo-partial")
    ap.add_argument("--duration", type=duration_arg("duration", MAX_DURATION_S), default=None,
                    help=f"episode length (s, in (0, {MAX_DURATION_S:g}]; default the task's registered time limit, "
                         "10 s)")
    ap.add_argument("--out", default="out/tasks", help="folder for tasks.json and tasks.md (default out/tasks)")


if __name__ == "__main__":  # the study's one door is ``flutter-bench tasks``; this spelling reaches it
    import runpy
    import sys

    sys.argv[1:1] = ["tasks"]
    runpy.run_module("benchmarks.cli", run_name="__main__")
