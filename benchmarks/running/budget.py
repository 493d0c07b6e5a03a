"""The tuning budget of both sides in one record (``flutter-bench tuning``): per learned family
and task its search's ``tuning.json`` (:mod:`benchmarks.studies.search`), per classical law its design
choice (:mod:`benchmarks.studies.design_choice`): candidates tried, CPU-hours, the records used and the
chosen values.  The rule the record checks: every learned family's search spent at least the
classical side's CPU time (all its laws together), and the learned families' budgets are equal
(the declared CPU-hours of every search one number)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

from benchmarks.studies.search_record import selection_counts
from benchmarks.studies.search_replay import pruning_replay
from flutter_env._validate import FlutterInputError
from flutter_env.evaluation.distributions import describe, distribution
from flutter_env.records.files import finite_or_null

SCHEMA_VERSION = 1


def _read(path: Path, what: str) -> dict:
    try:
        d = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise FlutterInputError(f"{what} {path}: cannot read it as JSON ({exc})") from None
    if not isinstance(d, dict):
        raise FlutterInputError(f"{what} {path}: not a JSON object")
    return d


def classical_side(design_choice: dict) -> dict:
    """Per classical law: candidates, CPU-hours (None where the record predates its timing),
    records and the choice per Mach number."""
    out = {}
    for law, per in design_choice.get("laws", {}).items():
        cpu = [m.get("cpu_s") for m in per.values()]
        out[law] = {"candidates": sum(len(m["candidates"]) for m in per.values()),
                    "cpu_hours": None if None in cpu else sum(cpu) / 3600,
                    "records": {"seed": design_choice["seed"], "seed_range": design_choice["seed_range"],
                                "episodes": design_choice["episodes"], "duration_s": design_choice["duration_s"],
                                "qbar_ratio": design_choice["qbar_ratio"], "per": "candidate and Mach number"},
                    "chosen": {mach: m["chosen"] for mach, m in per.items()}}
    return out


def json_kwargs(kw: dict) -> str:
    """Recorded environment arguments in words (``mach choice 0.7, 0.9, qbar_ratio range [1, 2]``;
    a distribution through :func:`flutter_env.evaluation.distributions.describe`)."""
    return ", ".join(f"{k} {describe(distribution(k, v, float)) if isinstance(v, (dict, list, tuple)) else v}"
                     for k, v in kw.items())


def learned_side(search: dict) -> dict:
    b = search["budget"]
    return {"family": search["family"], "task": search["task"], "candidates": b["candidates"],
            "complete": b["complete"], "pruned": b["pruned"], "failed": b["failed"], "cpu_hours": b["cpu_hours"],
            "declared_cpu_hours": b["declared_cpu_hours"], "trial_timesteps": b["trial_timesteps"],
            "records": search["records"], "chosen": search["chosen"]}


def selection_side(searches: Sequence[str | Path]) -> dict:
    """Every search's selection check (``selection.json``, where it ran) in one count: the trials
    whose selected checkpoint is not their final weights, selected against final on fresh
    validation records (:func:`benchmarks.studies.search_record.selection_counts`), and the
    two-sided sign test of the untied ones by the selection's rule."""
    from scipy.stats import binomtest

    rows, checked = [], []
    for s in searches:
        if (Path(s) / "selection.json").is_file():
            rows += _read(Path(s) / "selection.json", "selection check")["rows"]
            checked.append(str(s))
    counts = selection_counts(rows)
    untied = counts["rule"]["better"] + counts["rule"]["worse"]
    return {"searches": checked, "trials_compared": len(rows), **counts,
            "sign_test_p": None if not untied else float(binomtest(counts["rule"]["better"], untied).pvalue)}


def pruning_side(searches: Sequence[str | Path]) -> dict:
    """Per search its pruning replayed from the record (:func:`benchmarks.studies.search_replay.pruning_replay`):
    the trials the step-keyed replay does not reproduce, those whose decision today's rung keys
    change, and how many from the first a rerun would repeat."""
    out = {}
    for s in searches:
        if not ((Path(s) / "search.json").is_file() and (Path(s) / "trials.jsonl").is_file()):
            continue  # a tuning record alone: nothing to replay
        rep = pruning_replay(s)
        out[str(s)] = {k: rep[k] for k in ("pruner_keys", "trials", "unreproduced", "changed", "unchanged")}
    return out


def budget_record(searches: Sequence[str | Path], design_choice: str | Path) -> dict:
    """The record of the module docstring."""
    learned = {}
    for s in searches:
        rec = _read(Path(s) / "tuning.json", "search record")
        if rec.get("side") != "learned" or "budget" not in rec:
            raise FlutterInputError(f"{s}/tuning.json is not a search's tuning record")
        kw = rec.get("env_kwargs")
        where = (rec["task"] or "FlutterPaperWing-v0") + (f" with {json_kwargs(kw)}" if kw else "")
        name = f"{rec['family']} @ {where}"
        learned[name if name not in learned else f"{name} ({Path(s).name})"] = {"search": str(s),
                                                                                 **learned_side(rec)}
    selection = selection_side(searches)
    classical = classical_side(_read(Path(design_choice), "design choice record"))
    known = [v["cpu_hours"] for v in classical.values()]
    total = None if None in known else sum(known)
    declared = sorted({v["declared_cpu_hours"] for v in learned.values()})
    check = {"classical_cpu_hours": total, "learned_declared_cpu_hours": declared,
             "learned_budgets_equal": len(declared) <= 1,
             "every_learned_family_at_least_the_classical_side": None if total is None else all(
                 v["cpu_hours"] >= total for v in learned.values())}
    return finite_or_null({"schema_version": SCHEMA_VERSION, "learned": learned, "classical": classical,
                           "check": check, "selection": selection, "pruning": pruning_side(searches)})


__all__ = ["budget_record", "classical_side", "pruning_side", "selection_side"]
