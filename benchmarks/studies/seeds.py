"""After a sweep: each family's median seed by its validation score, the shipped policy folder
promoted from it (``flutter-bench promote``), and the aggregate recomputed from the evaluations
on disk (``flutter-bench sweep --reaggregate``)."""

from __future__ import annotations

import json
from pathlib import Path

from agents.controllers.policy_files import policy_folder
from agents.learners.callbacks import read_best
from agents.learners.checkpoint import atomic_dir
from benchmarks.report.verdict import profile_figure, sweep_report
from benchmarks.studies.verdict import ORACLE, aggregate
from flutter_env._validate import FlutterInputError
from flutter_env.records.files import read_json, read_record, write_record, write_text
from flutter_env.tasks import task


def validation_score(run: str | Path) -> tuple:
    """A run's validation score: its best periodic evaluation on the train split's own
    conditions (``best_score.json``: survival, then -rms δ), then that evaluation's mean return;
    for a run with no best/ (its curriculum never widened: the sweep judges its final weights)
    its last periodic evaluation, that of the final weights, on the same records; the test
    split plays no part."""
    import math

    path = Path(run) / "best_score.json"
    sc = read_best(path)
    if sc is not None:
        return sc + (float(read_json(path)["evaluation"].get("mean_return", -math.inf)),)
    rows = Path(run) / "evaluations.jsonl"
    lines = rows.read_text().splitlines() if rows.is_file() else []
    if not lines:
        return (-math.inf, -math.inf, -math.inf)
    last = json.loads(lines[-1])  # the shape of best_score.json's score (callbacks.score), then the return
    rms = last.get("td_rms_delta_deg_per_mps")
    return (float(last["survival_rate"]), -float(rms) if rms is not None else -math.inf,
            float(last.get("time_fraction", -math.inf)), float(last.get("mean_return", -math.inf)))


def median_seeds(out: str | Path, families: dict[str, list[str]]) -> dict:
    """Each family's median seed by :func:`validation_score` (the lower median for an even
    number of seeds): the run a family's shipped name points at."""
    out = Path(out)
    res = {}
    for fam, runs in families.items():
        score = {r: validation_score(out / "runs" / r) for r in runs}
        ranked = sorted(runs, key=lambda r: (score[r], r))
        pick = ranked[(len(ranked) - 1) // 2]
        res[fam] = {"run": pick, "ranking_by_validation": ranked,
                    "validation_score": [None if abs(v) == float("inf") else v for v in score[pick]]}
    return res


def reaggregate(out: str | Path, n_resamples: int = 2000) -> dict:
    """A finished sweep's aggregate recomputed from its evaluations on disk (no training, no
    evaluation: ``flutter-bench sweep --reaggregate``), for a change of the statistics; its
    families, classical laws and split kept from ``aggregate.json``, the median seeds recomputed
    from the run folders (:func:`median_seeds`; kept where the runs are not on disk)."""
    out = Path(out)
    try:
        old = read_record(out / "aggregate.json")
        evaluations = {}
        for name in [r for e in old["families"].values() for r in e["runs"]] + list(old["classical"]):
            path = out / "evaluations" / f"{name.replace(ORACLE, '.oracle')}.json"
            evaluations[name] = read_record(path)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise FlutterInputError(f"--reaggregate {out}: not a finished sweep's folder ({exc})") from None
    families = {f: e["runs"] for f, e in old["families"].items()}
    classical = [c for c in old["classical"] if not c.endswith(ORACLE)]
    agg = aggregate(evaluations, families, classical, old["conditions"], n_resamples=n_resamples)
    agg["split"] = old["split"]
    if all((out / "runs" / r).is_dir() for runs in families.values() for r in runs):
        agg["median_seed"] = median_seeds(out, families)
    elif "median_seed" in old:
        agg["median_seed"] = old["median_seed"]
    write_record(out / "aggregate.json", agg, indent=2, default=float)
    write_text(out / "report.md", sweep_report(agg, evaluations))
    profile_figure(agg, out / "profile.png")
    return agg


def promote(out: str | Path, family: str, target: str | Path, task_id: str | None = None) -> dict:
    """Copy a family's median seed (:func:`median_seeds`) as a policy folder ``target`` (written
    under a temporary name, then renamed), its config.json carrying where it came from.  ``out``
    is a sweep's folder, or a folder of a task's seed runs (``runs/FAMILY-seedK``, trained by
    ``flutter-bench train --task``: no sweep aggregate), whose family is the runs so named; there
    the ranking is written to ``out/median_seed.json``.  ``task_id``: the task the runs were
    trained on (their recorded environment arguments must be the task's), recorded as the
    policy's ``trained_on``, by which the task's reference scores find it."""
    import shutil

    out = Path(out)
    agg_path = out / "aggregate.json"
    if agg_path.is_file():
        agg = read_record(agg_path)
        med = agg.get("median_seed") or median_seeds(out, {f: e["runs"] for f, e in agg["families"].items()})
    else:
        runs = sorted(p.name for p in (out / "runs").glob(f"{family}-seed*") if (p / "summary.json").is_file())
        if not runs:
            raise FlutterInputError(f"--sweep {out}: no aggregate.json (run the sweep to its end first) and no "
                                    f"finished runs/{family}-seed*")
        med = median_seeds(out, {family: runs})
    if family not in med:
        raise FlutterInputError(f"--family {family!r} is not in {out}; valid: {', '.join(med)}")
    run = med[family]["run"]
    src = policy_folder(out / "runs" / run)  # as the sweep judged it: best/, else final/
    if not (src / "policy.safetensors").is_file():
        raise FlutterInputError(f"{src}: no policy.safetensors")
    cfg = read_json(src / "config.json")
    cfg["promoted_from"] = {"sweep": str(out), "family": family, "run": run,
                            "validation_score": med[family]["validation_score"],
                            "ranking_by_validation": med[family]["ranking_by_validation"]}
    if task_id is not None:
        cfg["trained_on"] = _trained_on(task_id, cfg, src)
    if not agg_path.is_file():  # the folder's other families' rankings kept
        ranks = out / "median_seed.json"
        kept = {k: v for k, v in read_record(ranks).items() if k != "schema_version"} if ranks.is_file() else {}
        write_record(ranks, {**kept, family: med[family]}, indent=1, default=float)

    def write(tmp: Path) -> None:
        shutil.copytree(src, tmp, dirs_exist_ok=True)
        (tmp / "config.json").write_text(json.dumps(cfg, indent=2, default=str))

    atomic_dir(Path(target), write)
    return cfg["promoted_from"]


def _trained_on(task_id: str, cfg: dict, src: Path) -> dict:
    """The ``trained_on`` record of a policy promoted for a task: the task's id, once every one of
    its environment arguments is the run's (JSON-compared: a recorded tuple reads back a list)."""
    t = task(task_id)
    want = json.loads(json.dumps(t.kwargs))
    have = cfg.get("env_kwargs", {})
    off = {k: (v, have.get(k)) for k, v in want.items() if have.get(k) != v}
    if off:
        k, (v, got) = next(iter(off.items()))
        raise FlutterInputError(f"--task {task_id}: {src} was trained with {k}={got!r}, the task sets {k}={v!r}")
    ev = cfg.get("eval") or {}
    how = (f"{ev['episodes']} x {ev['duration_s']:g} s every {ev['every']} steps" if {"episodes", "duration_s", "every"}
           <= set(ev) else "its periodic evaluation")
    return {"task": t.id, "command": cfg.get("command"),
            "note": f"the validation-median seed (promoted_from), the checkpoint its periodic evaluation selected "
                    f"({how}; validation seeds, at the task's condition)"}


__all__ = ["median_seeds", "promote", "reaggregate", "validation_score"]
