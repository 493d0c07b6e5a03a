"""A search's pruning replayed from its record (benchmarks.studies.search_replay) and a rerun that
keeps the unchanged part. References: Optuna's median pruner worked by hand on a four-trial
record, and the shipped searches' own records (the step-keyed replay must reproduce what they
recorded)."""

import dataclasses
import json
from pathlib import Path

import pytest

import benchmarks.studies.search as search
from benchmarks.studies.search import SearchConfig
from benchmarks.studies.search_replay import keep_unchanged, pruning_replay
from flutter_env._validate import FlutterInputError
from flutter_env.records.files import write_record

ROOT = Path(__file__).resolve().parents[2]
CONFIG = SearchConfig(trial_timesteps=6_000_000, rungs=4, pruner_startup=3, startup_trials=10)


def _record(folder: Path) -> None:
    """Four trials: three complete at rollouts of 1 507 328 and 1 503 232 steps a rung, then one
    pruned at its first rung with 0.3 (below the median 0.5 of the two completes of its own
    rollout, above the median 0.13 of all three)."""
    folder.mkdir()
    write_record(folder / "search.json", CONFIG.to_json(), indent=2)
    plan = [("complete", 1507328, [0.87, 0.9, 0.9, 0.9]), ("complete", 1503232, [0.0, 0.0, 0.0, 0.0]),
            ("complete", 1507328, [0.13, 0.2, 0.2, 0.2]), ("pruned", 1507328, [0.3])]
    events, done = [], []
    for n, (state, every, values) in enumerate(plan):
        params = search._study(CONFIG, done, n).ask({p.name: p.distribution() for p in CONFIG.space}).params
        rungs = {every * (k + 1): v for k, v in enumerate(values)}
        events.append({"trial": n, "event": "start", "params": params})
        events += [{"trial": n, "event": "rung", "step": s, "survival_rate": v, "objective": v, "cpu_s": 1.0}
                   for s, v in rungs.items()]
        events.append({"trial": n, "event": "end", "state": state, "cpu_s": 1.0, "survival_rate": values[-1],
                       "objective": values[-1], "best_step": None})
        done.append({"number": n, "params": params, "state": state, "objective": values[-1],
                     "rungs": {str(s): v for s, v in rungs.items()}})
        (folder / "trials" / f"{n:04d}").mkdir(parents=True)
        (folder / "trials" / f"{n:04d}" / "hyperparams.yml").write_text(f"trial {n}\n")
    (folder / "trials.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))


def test_the_replay_reproduces_the_record_and_finds_the_decision_the_rung_keys_change(tmp_path):
    _record(tmp_path / "old")
    rep = pruning_replay(tmp_path / "old")
    assert rep["unreproduced"] == []
    assert [(r["stop_step_keys"], r["stop_rung_keys"]) for r in rep["rows"]] == [
        (None, None), (None, None), (None, None), (1, "beyond the record")]
    assert rep["changed"] == [3] and rep["unchanged"] == 3


def test_a_rerun_keeps_the_unchanged_trials_and_refuses_another_search(tmp_path):
    _record(tmp_path / "old")
    assert keep_unchanged(tmp_path / "old", tmp_path / "new", CONFIG) == 3
    kept = search.trials_of(search.read_events(tmp_path / "new"))
    assert sorted(kept) == [0, 1, 2] and all(t["state"] == "complete" for t in kept.values())
    assert sorted(p.name for p in (tmp_path / "new" / "trials").iterdir()) == ["0000", "0001", "0002"]
    with pytest.raises(FlutterInputError, match="not empty"):
        keep_unchanged(tmp_path / "old", tmp_path / "new", CONFIG)
    with pytest.raises(FlutterInputError, match="other settings"):
        keep_unchanged(tmp_path / "old", tmp_path / "other", dataclasses.replace(CONFIG, seed=1))


@pytest.mark.parametrize("folder", sorted(p.parent.name for p in (ROOT / "results" / "search").glob("*/search.json")))
def test_the_shipped_searches_replay_as_recorded(folder):
    # Reference: each shipped search's own trials.jsonl: keyed as it ran (by the raw step before
    # the mend, by the rung index since), the replay stops exactly the trials the record says
    # were pruned, each at its last rung
    assert pruning_replay(ROOT / "results" / "search" / folder)["unreproduced"] == []


def test_a_search_run_before_the_mend_is_continued_only_in_a_new_folder(tmp_path):
    _record(tmp_path / "old")  # its search.json names no pruner keys: the step-keyed pruner
    with pytest.raises(FlutterInputError, match="keyed by evaluation step .* --keep-from"):
        search.run_search(CONFIG, tmp_path / "old", progress=False)
    keep_unchanged(tmp_path / "old", tmp_path / "new", CONFIG)
    assert pruning_replay(tmp_path / "new")["pruner_keys"] == "rung"


def test_the_selection_check_keeps_the_rows_it_holds_and_a_rerun_copies_the_kept_ones(tmp_path):
    # Reference: a row on record for trial 0 (selected at its second rung, its run folder gone):
    # the rerun's check returns it as recorded instead of loading weights that are not there
    from benchmarks.studies.search_record import FRESH_SEED, selection_check
    from flutter_env.evaluation.runs import PROTOCOL

    _record(tmp_path / "old")
    events = [json.loads(x) for x in (tmp_path / "old" / "trials.jsonl").read_text().splitlines()]
    for e in events:
        if e["trial"] == 0 and e["event"] == "end":
            e["best_step"] = 2 * 1507328
    (tmp_path / "old" / "trials.jsonl").write_text("".join(json.dumps(e) + "\n" for e in events))
    records = {"seed": FRESH_SEED, "seed_range": PROTOCOL.seed_range(FRESH_SEED, CONFIG.eval_episodes),
               "episodes": CONFIG.eval_episodes, "duration_s": CONFIG.eval_duration}
    row = {"trial": 0, "best_step": 2 * 1507328, "best_survival": 0.9, "final_survival": 0.8,
           "best_rms_delta_deg_per_mps": 1.0, "final_rms_delta_deg_per_mps": 1.0}
    write_record(tmp_path / "old" / "selection.json", {"records": records, "rows": [row]})
    keep_unchanged(tmp_path / "old", tmp_path / "new", CONFIG)
    rec = selection_check(CONFIG, tmp_path / "new", progress=False)
    assert rec["rows"] == [row] and rec["by_rule"] == {"better": 1, "worse": 0, "ties": 0}
