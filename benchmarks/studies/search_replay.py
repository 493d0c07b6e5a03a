"""A search's pruning decisions replayed from its record (``trials.jsonl``), and a rerun under
today's pruner that keeps the part of the record the pruner does not change.

For each finished trial: the first rung at which Optuna's median pruner, given the trials
finished before it, stops it, once with the rungs keyed by the raw evaluation step (the pruner
of the searches before the mend of :func:`benchmarks.studies.search.rung_of`) and once keyed by
the rung index; and whether today's study, holding the trials before it, proposes the point it
recorded.  Only recorded values enter, so the replay keyed as the search ran (``pruner_keys`` in
its search.json; "step" where it records none) must reproduce what happened (each pruned trial
stopped at its last rung, each complete one never): the replay's own check.
Before the first trial whose decision the rung keys change, today's search makes the same
decisions on the same values and draws the same points, and training is deterministic: those
trials are what a rerun would compute, and :func:`keep_unchanged` starts a rerun with them."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

from benchmarks.studies.search import SearchConfig, _study, rung_of, write_settings
from benchmarks.studies.search_record import TRIALS, read_events, trials_of
from flutter_env._validate import FlutterInputError
from flutter_env.records.files import read_json, read_record, write_record, write_text


def _stop(config: SearchConfig, before: list[dict], t: dict, key) -> int | str | None:
    """The rung at which the pruner stops trial ``t``: None where it runs to the end,
    ``"beyond the record"`` where it would go on past the trial's last recorded rung."""
    from optuna.trial import TrialState, create_trial

    study = _study(config, before, t["number"], key)
    dists = {p.name: p.distribution() for p in config.space}
    steps = sorted(t["rungs"])
    for j, step in enumerate(steps):
        if step >= config.trial_timesteps:
            return None
        running = create_trial(state=TrialState.RUNNING, params=t["params"],
                               distributions={k: dists[k] for k in t["params"]},
                               intermediate_values={key(s): float(t["rungs"][s]) for s in steps[:j + 1]})
        if study.pruner.prune(study, running):
            return rung_of(config, step)
    return "beyond the record" if t["state"] == "pruned" else None


def _proposed(config: SearchConfig, before: list[dict], t: dict) -> bool:
    """Whether today's study, holding ``before``, proposes ``t``'s recorded point, each value to
    a relative 1e-12 (TPE's arithmetic may differ in the last digit between machines); trial 0
    of a search that enqueues the shipped point is that point, not a draw."""
    if t["number"] == 0 and config.enqueue_shipped:
        return True
    study = _study(config, before, t["number"])
    drawn = study.ask({p.name: p.distribution() for p in config.space}).params
    return drawn.keys() == t["params"].keys() and all(
        drawn[k] == v or (isinstance(v, float) and math.isclose(drawn[k], v, rel_tol=1e-12, abs_tol=0.0))
        for k, v in t["params"].items())


def pruning_replay(folder: str | Path) -> dict:
    """The replay of the module docstring for the search in ``folder``: per finished trial its
    recorded state, last rung and the rung each keying stops it at; the trials the step-keyed
    replay does not reproduce; the trials whose decision the rung keys change; and how many
    trials from the first on today's search would repeat (``unchanged``)."""
    folder = Path(folder)
    settings = read_json(folder / "search.json")
    config = SearchConfig.from_json(settings)
    ran = settings.get("pruner_keys", "step")  # the searches before the mend recorded none
    trials = trials_of(read_events(folder))
    # the earliest searches scored survival alone and recorded no objective beside it
    done = [{**trials[k], "objective": trials[k].get("objective", trials[k].get("survival_rate"))}
            for k in sorted(trials) if trials[k]["state"] in ("complete", "pruned", "failed")]
    rows = []
    for i, t in enumerate(done):
        last = rung_of(config, max(t["rungs"])) if t["rungs"] else None
        rows.append({"trial": t["number"], "state": t["state"], "last_rung": last,
                     "recorded_stop": last if t["state"] == "pruned" else None,
                     "stop_step_keys": _stop(config, done[:i], t, int),
                     "stop_rung_keys": _stop(config, done[:i], t, lambda s: rung_of(config, s))})
    unreproduced = [r["trial"] for r in rows if r["state"] != "failed" and r[f"stop_{ran}_keys"] != r["recorded_stop"]]
    changed = [r["trial"] for r in rows if r["stop_step_keys"] != r["stop_rung_keys"]] if ran == "step" else []
    unchanged = 0
    for i, t in enumerate(done):
        if t["number"] != i or (changed and i >= changed[0]) or unreproduced or not _proposed(config, done[:i], t):
            break
        unchanged += 1
    return {"search": str(folder), "pruner_keys": ran, "trials": len(rows), "unreproduced": unreproduced,
            "changed": changed,
            "unchanged": unchanged, "rows": rows}


def keep_unchanged(record: str | Path, out: str | Path, config: SearchConfig) -> int:
    """Start the search ``config`` in the new folder ``out`` with the trials of the finished
    search ``record`` that today's pruner does not change (:func:`pruning_replay`'s
    ``unchanged``: their events and folders, copied); returns how many.  ``record`` must hold
    a search of the same settings."""
    record, out = Path(record), Path(out)
    if not (record / "search.json").is_file():
        raise FlutterInputError(f"--keep-from {record}: no search.json there; name a search folder")
    if SearchConfig.from_json(read_json(record / "search.json")).key() != config.key():
        raise FlutterInputError(f"--keep-from {record}: that search has other settings than this one")
    if out.exists() and any(out.iterdir()):
        raise FlutterInputError(f"--keep-from needs a new --out folder; {out} is not empty")
    n = pruning_replay(record)["unchanged"]
    out.mkdir(parents=True, exist_ok=True)
    lines = [json.dumps(ev) for ev in read_events(record) if ev["trial"] < n]
    for k in range(n):
        shutil.copytree(record / "trials" / f"{k:04d}", out / "trials" / f"{k:04d}")
    write_text(out / TRIALS, "".join(x + "\n" for x in lines))
    if (record / "selection.json").is_file():  # the kept trials' selection rows (their run folders may be gone)
        sel = read_record(record / "selection.json")
        write_record(out / "selection.json", {**sel, "rows": [r for r in sel["rows"] if r["trial"] < n]})
    write_settings(config, out)
    return n


__all__ = ["keep_unchanged", "pruning_replay"]
