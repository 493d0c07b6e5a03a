"""A search's record (:mod:`benchmarks.studies.search`): its events in ``trials.jsonl``, the trials they
describe, the choice, ``tuning.json`` and the selection check's ``selection.json``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

from agents.controllers.registry import make_controller
from agents.learners.run_config import evaluation_kwargs
from agents.learners.search_space import apply_params, base_entry, space_to_data
from agents.learners.threads import single_threaded
from flutter_env._validate import FlutterInputError
from flutter_env.config import EnvConfig
from flutter_env.evaluation.runs import PROTOCOL, run_episodes
from flutter_env.records.files import finite_or_null, read_record, write_text
from flutter_env.wings import get_wing

if TYPE_CHECKING:
    from benchmarks.studies.search import SearchConfig

SCHEMA_VERSION = 1
TRIALS = "trials.jsonl"
#: fresh validation records for the selection check (apart from the selection's own, 10 000 on)
FRESH_SEED = 40_000


def read_events(folder: Path) -> list[dict]:
    """The search's record, line by line (a torn last line, from a kill mid-write, is dropped)."""
    path = folder / TRIALS
    if not path.is_file():
        return []
    out = []
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):
        try:
            ev = json.loads(line)
        except ValueError:
            if i == len(lines) - 1:
                break
            raise FlutterInputError(f"{path}: line {i + 1} is not JSON; the record is damaged") from None
        if not isinstance(ev, dict) or not isinstance(ev.get("trial"), int) or ev.get("event") not in (
                "start", "rung", "end"):
            raise FlutterInputError(f"{path}: line {i + 1} is not an event of this project's searches")
        out.append(ev)
    return out


def append_event(folder: Path, event: dict) -> None:
    with open(folder / TRIALS, "a") as fh:
        fh.write(json.dumps(finite_or_null(event), allow_nan=False) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def objective(row: dict, episodes: int) -> float:
    """The search's one number (:mod:`benchmarks.studies.search`): J = s + f / (n + 1)."""
    return float(row["survival_rate"]) + float(row.get("time_fraction") or 0.0) / (int(episodes) + 1)


def trials_of(events: list[dict]) -> dict[int, dict]:
    """Per trial number: its point, rungs (step -> survival), CPU seconds, state and score."""
    trials: dict[int, dict] = {}
    for ev in events:
        t = trials.setdefault(ev["trial"], {"number": ev["trial"], "rungs": {}, "cpu_s": 0.0, "state": "running"})
        if ev["event"] == "start":
            t["params"] = ev["params"]
        elif ev["event"] == "rung":
            t["rungs"][int(ev["step"])] = ev.get("objective", ev["survival_rate"])
            t["cpu_s"] = float(ev["cpu_s"])
        else:
            t.update({k: ev[k] for k in ("state", "cpu_s", "score", "survival_rate", "objective",
                                         "td_rms_delta_deg_per_mps",
                                         "td_rms_delta_rate_deg_s_per_mps", "best_step", "wall_s") if k in ev})
    return trials


def rank_key(t: dict) -> tuple:
    """The choice rule: most survivors, then lowest rms δ, then the longest time survived; earlier trial on a tie."""
    rms = t.get("td_rms_delta_deg_per_mps")
    return (-(t.get("survival_rate") or 0.0), rms if rms is not None else float("inf"), -(t.get("objective") or 0.0),
            t["number"])


def tuning_record(config: SearchConfig, out: Path, wall_s: float | None = None) -> dict:
    """The search's ``tuning.json``: the budget declared and spent, the records, every trial and
    the chosen point (its YAML in ``trials/NNNN/hyperparams.yml``)."""
    trials = sorted(trials_of(read_events(out)).values(), key=lambda t: t["number"])
    done = [t for t in trials if t["state"] != "running"]
    chosen = min((t for t in done if t["state"] == "complete"), key=rank_key, default=None)
    states = [t["state"] for t in done]
    rec = {"schema_version": SCHEMA_VERSION, "side": "learned", "family": config.family, "task": config.task,
           "env_kwargs": config.env_kwargs,
           "budget": {"declared_cpu_hours": config.budget_cpu_hours, "declared_trials": config.trials,
                      "cpu_hours": sum(t["cpu_s"] for t in done) / 3600, "candidates": len(done),
                      "complete": states.count("complete"), "pruned": states.count("pruned"),
                      "failed": states.count("failed"), "trial_timesteps": config.trial_timesteps,
                      "rungs": config.rungs, "this_session_wall_s": wall_s},
           "records": {"seed": PROTOCOL.training_eval_seed,
                       "seed_range": PROTOCOL.seed_range(PROTOCOL.training_eval_seed, config.eval_episodes),
                       "episodes": config.eval_episodes, "duration_s": config.eval_duration,
                       "condition": "the wing's design condition (flutter_env.tasks.design_condition)",
                       "evaluations": len(done) and sum(len(t["rungs"]) for t in done)},
           "rule": "most surviving selection episodes, then lowest rms δ of the survivors, then the longest time "
                   "survived (the run's selected checkpoint); TPE and the median pruner (each rung but the last) on "
                   "J = survival + time share / (episodes + 1)",
           "space": space_to_data(config.space),
           "first_candidate": "the shipped hyperparameters" if config.enqueue_shipped else "drawn",
           "chosen": None, "trials": trials}
    if chosen is not None:
        _, curriculum = apply_params(config.algo, base_entry(config.algo, config.entry), chosen["params"])
        rec["chosen"] = {"trial": chosen["number"], "params": chosen["params"],
                         "survival_rate": chosen["survival_rate"], "objective": chosen.get("objective"),
                         "td_rms_delta_deg_per_mps": chosen["td_rms_delta_deg_per_mps"],
                         "hyperparams": str(Path("trials") / f"{chosen['number']:04d}" / "hyperparams.yml"),
                         "curriculum": curriculum if config.draws_qbar else None}
    return rec


def selection_counts(rows: list[dict]) -> dict:
    """Selected against final weights over a selection check's ``rows``: better / worse / ties on
    survival alone (``survival``), and by the selection's own rule (``rule``: survival, then the
    lower rms δ of the survivors, the first two keys of :func:`agents.learners.callbacks.score`:
    the rows carry no time share; no survivor ranks below any)."""
    def key(r: dict, which: str) -> tuple:
        rms = r[f"{which}_rms_delta_deg_per_mps"]
        return r[f"{which}_survival"], -math.inf if rms is None else -rms

    out = {}
    for name, k in (("survival", lambda r, w: r[f"{w}_survival"]), ("rule", key)):
        better = sum(k(r, "best") > k(r, "final") for r in rows)
        worse = sum(k(r, "best") < k(r, "final") for r in rows)
        out[name] = {"better": better, "worse": worse, "ties": len(rows) - better - worse}
    return out


def selection_check(config: SearchConfig, out: str | Path, progress: bool = True) -> dict:
    """Whether the protocol's selection picks a better checkpoint than the final weights: every
    complete trial whose selected checkpoint (best/) is not its final one, both evaluated on
    fresh validation records (the selection's count and length, seeds from
    :data:`FRESH_SEED`); written to ``selection.json``.  A row the folder's ``selection.json``
    already holds for the same trial, selected step and records is kept, not recomputed (a
    kept trial of :func:`benchmarks.studies.search_replay.keep_unchanged` has no run folder)."""
    from tqdm import tqdm

    out = Path(out)
    records = {"seed": FRESH_SEED, "seed_range": PROTOCOL.seed_range(FRESH_SEED, config.eval_episodes),
               "episodes": config.eval_episodes, "duration_s": config.eval_duration}
    done = {}
    if (out / "selection.json").is_file():
        old = read_record(out / "selection.json")
        if old.get("records") == records:
            done = {(r["trial"], r["best_step"]): r for r in old["rows"]}
    trials = [t for t in trials_of(read_events(out)).values() if t["state"] == "complete"]
    kw = {**evaluation_kwargs(config.env_kwargs), "observation": config.obs}
    env = EnvConfig.from_kwargs(**kw)
    wing, mach = get_wing(env.wing), env.nominal_mach
    rows = []
    for t in tqdm(trials, desc="selection check", unit="trial", disable=not progress):
        run = out / "trials" / f"{t['number']:04d}" / "run"
        if t["best_step"] is None or t["best_step"] == max(int(k) for k in t["rungs"]):
            continue  # nothing selected, or the selection is the final weights
        if (t["number"], t["best_step"]) in done:
            rows.append(done[t["number"], t["best_step"]])
            continue
        with single_threaded():  # a residual: its base designed at the Mach number, as the registry does
            ev = {k: run_episodes(make_controller(f"ppo:{run / k}", wing, mach), kw, config.eval_episodes,
                                  config.eval_duration, FRESH_SEED) for k in ("best", "final")}
        rows.append({"trial": t["number"], "best_step": t["best_step"],
                     **{f"{k}_survival": v["survival_rate"] for k, v in ev.items()},
                     **{f"{k}_rms_delta_deg_per_mps": v["td_rms_delta_deg_per_mps"] for k, v in ev.items()}})
    counts = selection_counts(rows)
    rec = {"schema_version": SCHEMA_VERSION, "records": records, "trials_compared": len(rows),
           "best_better": counts["survival"]["better"], "best_worse": counts["survival"]["worse"],
           "ties": counts["survival"]["ties"], "by_rule": counts["rule"], "rows": rows}
    write_text(out / "selection.json", json.dumps(finite_or_null(rec), indent=1, allow_nan=False) + "\n")
    return rec


__all__ = ["FRESH_SEED", "append_event", "objective", "rank_key", "read_events", "selection_check",
           "selection_counts", "trials_of",
           "tuning_record"]
