"""The hyperparameter search (benchmarks.studies.search, agents.learners.search_space): the space's
checks, a point's rl-zoo entry, and a search's resume after an interruption — the reference is
the same search run without interruption (same points, same scores, no trial run twice)."""

import json
import math

import pytest

import benchmarks.studies.search as search
from agents.learners.run_config import SHIPPED_CURRICULUM
from agents.learners.search_space import SPACES, Param, apply_params, shipped_point, space_from_data
from benchmarks.cli import main
from benchmarks.studies.search import SearchConfig, base_entry, read_events, run_search, trials_of
from flutter_env._validate import FlutterInputError

TINY = dict(trials=2, startup_trials=1, trial_timesteps=2048, rungs=2, n_envs=8, eval_episodes=2, eval_duration=0.5)


@pytest.mark.parametrize("spec, words", [
    ({"learning_rate": {"log": [1e-3, 1e-4]}}, "learning_rate: the range [0.001, 0.0001] is empty or inverted"),
    ({"gamma": {"uniform": [0.9, 0.9]}}, "gamma: the range [0.9, 0.9] is empty"),
    ({"gamma": {"uniform": [0.9, math.inf]}}, "gamma: high must be a finite number"),
    ({"learning_rate": {"log": [0.0, 1e-3]}}, "learning_rate: a log range needs low > 0"),
    ({"n_epochs": {"int": [2.5, 8]}}, "n_epochs: an int range needs integer bounds"),
    ({"net_width": {"choice": []}}, "net_width: choice needs a non-empty list"),
    ({"warp_factor": {"uniform": [1, 2]}}, "unknown hyperparameter 'warp_factor' for ppo"),
    ({"gamma": {"normal": [0.9, 0.99]}}, "gamma: kind must be one of log, uniform, int, choice"),
])
def test_a_bad_space_is_one_line_naming_the_parameter(spec, words):
    with pytest.raises(FlutterInputError, match=words.replace("[", r"\[").replace("]", r"\]")) as exc:
        space_from_data("ppo", spec)
    assert "\n" not in str(exc.value)


def test_space_entries_replace_the_defaults_and_null_drops_one():
    space = space_from_data("ppo", {"n_epochs": {"int": [3, 4]}, "clip_range": None})
    names = [p.name for p in space]
    assert "clip_range" not in names and len(names) == len(SPACES["ppo"]) - 1
    assert next(p for p in space if p.name == "n_epochs") == Param("n_epochs", "int", 3, 4)


def test_a_point_becomes_a_valid_rollout_shape_and_schedule():
    hp, cur = apply_params("ppo", base_entry("ppo"), {"learning_rate": 1e-3, "lr_schedule": "linear", "n_steps": 256,
                                                      "minibatches": 4, "net_width": 32, "log_std_init": -2.0,
                                                      "norm_reward": False, "curriculum_qbar_ratio": 1.2,
                                                      "curriculum_survival": 0.4})
    assert hp["batch_size"] == 64 * 256 // 4 and hp["learning_rate"] == "lin_0.001"
    assert hp["policy_kwargs"] == {"net_arch": [32, 32], "log_std_init": -2.0}
    assert hp["normalize"]["norm_reward"] is False and hp["normalize"]["norm_obs"] is True
    assert cur == {"qbar_ratio": 1.2, "survival": 0.4}


def test_the_curriculum_is_searched_only_where_the_run_draws_its_qbar():
    fixed = SearchConfig(task="FlutterGoland-v0")
    drawn = SearchConfig(env_kwargs={"qbar_ratio": {"uniform": [1.0, 2.0]}})
    assert "curriculum_qbar_ratio" not in [p.name for p in fixed.space]
    assert "curriculum_qbar_ratio" in [p.name for p in drawn.space]


@pytest.mark.parametrize("algo", sorted(SPACES))
def test_the_shipped_point_maps_back_onto_the_shipped_yaml(algo):
    # reference: the algorithm's shipped YAML entry itself (apply_params of the point gives it back)
    point = shipped_point(algo, SPACES[algo], SHIPPED_CURRICULUM)
    assert set(point) == {p.name for p in SPACES[algo]}
    assert all(p.contains(point[p.name]) for p in SPACES[algo])
    hp, curriculum = apply_params(algo, base_entry(algo), point)
    shipped = base_entry(algo)
    lr = shipped["learning_rate"]
    assert (float(lr[4:]) if isinstance(lr, str) else lr) == point["learning_rate"]
    assert {k: v for k, v in hp.items() if k != "learning_rate" and v != shipped.get(k)} in ({}, {"use_sde": False})
    assert curriculum == SHIPPED_CURRICULUM


def test_a_shipped_value_outside_the_space_is_one_line():
    narrow = space_from_data("ppo", {"gamma": {"uniform": [0.95, 0.98]}})
    with pytest.raises(FlutterInputError, match=r"shipped ppo gamma = 0.99 lies outside the searched") as exc:
        shipped_point("ppo", narrow, SHIPPED_CURRICULUM)
    assert "\n" not in str(exc.value)


@pytest.mark.slow
def test_an_enqueued_search_trains_the_shipped_point_first(tmp_path):
    config = SearchConfig(task="FlutterSection-v0", enqueue_shipped=True, **{**TINY, "trials": 1})
    rec = run_search(config, tmp_path, progress=False)
    assert rec["first_candidate"] == "the shipped hyperparameters"
    assert rec["trials"][0]["params"] == shipped_point("ppo", config.space, SHIPPED_CURRICULUM)


@pytest.mark.parametrize("kw, words", [({"trials": 0}, "trials must be an integer"),
                                       ({"budget_cpu_hours": math.nan}, "budget_cpu_hours"),
                                       ({"eval_episodes": 10**6}, "eval_episodes must be an integer in"),
                                       ({"seed": 10**5}, "seed must be an integer in the training seed range"),
                                       ({"task": "FlutterNope-v0"}, "unknown task")])
def test_a_bad_search_option_is_one_line(kw, words):
    with pytest.raises(FlutterInputError, match=words):
        SearchConfig(**kw)


@pytest.mark.slow
def test_a_search_resumes_after_an_interruption_as_if_uninterrupted(tmp_path, monkeypatch):
    config = SearchConfig(task="FlutterSection-v0", **TINY)
    straight = run_search(config, tmp_path / "a", progress=False)
    # the same search, interrupted (Ctrl-C) right after trial 1's first rung, then rerun
    real = search._append
    calls = {"n": 0}

    def interrupting(folder, event):
        real(folder, event)
        if event["event"] == "rung" and event["trial"] == 1 and not calls["n"]:
            calls["n"] += 1
            raise KeyboardInterrupt()

    monkeypatch.setattr(search, "_append", interrupting)
    with pytest.raises(KeyboardInterrupt):
        run_search(config, tmp_path / "b", progress=False)
    monkeypatch.setattr(search, "_append", real)
    assert trials_of(read_events(tmp_path / "b"))[1]["state"] == "running"
    resumed = run_search(config, tmp_path / "b", progress=False)
    starts = [e["trial"] for e in read_events(tmp_path / "b") if e["event"] == "start"]
    assert starts == [0, 1]  # no trial started twice
    for a, b in zip(straight["trials"], resumed["trials"]):
        assert a["params"] == b["params"] and a["state"] == b["state"]
        assert a["survival_rate"] == b["survival_rate"] and a["rungs"] == b["rungs"]
    assert resumed["chosen"]["params"] == straight["chosen"]["params"]
    assert resumed["budget"]["candidates"] == 2 and resumed["records"]["seed_range"] == "validation"


@pytest.mark.slow
def test_a_finished_search_is_not_rerun_and_a_larger_budget_adds_trials(tmp_path):
    out = tmp_path / "s"
    config = SearchConfig(task="FlutterSection-v0", **{**TINY, "trials": 1})
    first = run_search(config, out, progress=False)
    again = run_search(config, out, progress=False)
    assert first["trials"] == again["trials"]
    more = run_search(SearchConfig(task="FlutterSection-v0", **{**TINY, "trials": 2}), out, progress=False)
    assert len(more["trials"]) == 2 and more["trials"][0] == first["trials"][0]
    with pytest.raises(FlutterInputError, match="holds a search with other settings"):
        run_search(SearchConfig(task="FlutterSection-v0", **{**TINY, "rungs": 1}), out, progress=False)


def test_the_command_line_refuses_a_bad_space_file_in_one_line(tmp_path, capsys):
    bad = tmp_path / "space.json"
    bad.write_text(json.dumps({"gamma": {"uniform": [0.99, 0.9]}}))
    assert main(["search", "--space", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "gamma" in err and "inverted" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_the_selection_check_compares_selected_and_final_weights_on_fresh_records(tmp_path):
    from benchmarks.studies.search import FRESH_SEED, selection_check

    config = SearchConfig(task="FlutterSection-v0", **{**TINY, "trials": 1, "rungs": 2})
    run_search(config, tmp_path, progress=False)
    rec = selection_check(config, tmp_path, progress=False)
    assert rec["records"]["seed"] == FRESH_SEED and rec["records"]["seed_range"] == "validation"
    assert rec["trials_compared"] == rec["best_better"] + rec["best_worse"] + rec["ties"] <= 1
    assert json.loads((tmp_path / "selection.json").read_text())["rows"] == rec["rows"]


def test_a_yaml_without_observation_normalisation_is_refused_in_one_line():
    from agents.learners.run_config import resolve_hyperparams

    with pytest.raises(FlutterInputError, match="norm_obs true"):
        resolve_hyperparams({"normalize": "{'norm_obs': False, 'norm_reward': True}"})


def test_the_budget_record_sets_each_search_against_the_classical_side(tmp_path):
    """Reference: the sums by hand — two classical laws of 0.5 and 0.25 CPU-h (in cpu_s per Mach
    number) are 0.75 CPU-h; a search of 1 CPU-h spent passes, one of 0.5 fails."""
    from benchmarks.report.tuning import tuning_table
    from benchmarks.running.budget import budget_record

    cand = [{"params": {"rate_weight": 1e-6}}]
    design = {"seed": 20000, "seed_range": "validation", "episodes": 64, "duration_s": 60.0, "qbar_ratio": 1.5,
              "laws": {"a": {"0.7": {"candidates": cand, "chosen": {"rate_weight": 1e-6}, "cpu_s": 900.0},
                             "0.9": {"candidates": cand, "chosen": {"rate_weight": 1e-5}, "cpu_s": 900.0}},
                       "b": {"0.7": {"candidates": cand * 2, "chosen": {"rho": 4.0}, "cpu_s": 900.0}}}}
    (tmp_path / "design.json").write_text(json.dumps(design))
    for name, spent in (("long", 1.0), ("short", 0.5)):
        (tmp_path / name).mkdir()
        rec = {"side": "learned", "family": "ppo-partial", "task": name, "chosen": None,
               "records": {"seed": 10000, "seed_range": "validation", "episodes": 64, "duration_s": 60.0},
               "budget": {"declared_cpu_hours": 1.0, "cpu_hours": spent, "candidates": 3, "complete": 1,
                          "pruned": 2, "failed": 0, "trial_timesteps": 100}}
        (tmp_path / name / "tuning.json").write_text(json.dumps(rec))
    one = budget_record([tmp_path / "long"], tmp_path / "design.json")
    assert one["classical"]["a"]["candidates"] == 2 and one["classical"]["b"]["cpu_hours"] == 0.25
    assert one["check"]["classical_cpu_hours"] == 0.75
    assert one["check"]["every_learned_family_at_least_the_classical_side"]
    both = budget_record([tmp_path / "long", tmp_path / "short"], tmp_path / "design.json")
    assert both["check"]["every_learned_family_at_least_the_classical_side"] is False
    assert both["check"]["learned_budgets_equal"] and "no trial completed" in tuning_table(both)
    (tmp_path / "tuning.json").write_text("{}")
    with pytest.raises(FlutterInputError, match="not a search's tuning record"):
        budget_record([tmp_path], tmp_path / "design.json")


def test_a_task_search_starts_from_its_wings_entry(tmp_path):
    # Reference: agents/hyperparams/ppo.yml's FlutterGoland-v0 entry (gamma 0.998, GAE lambda 0.98,
    # 512-step rollouts: the entry every run on the Goland wing reads); the paper wing's search
    # keeps the file's first entry
    from agents.learners.run_config import load_hyperparams
    from benchmarks.studies.search import trial_options

    goland = SearchConfig(task="FlutterGoland-v0", enqueue_shipped=True)
    assert goland.entry == "FlutterGoland-v0" and SearchConfig().entry == "FlutterSuppression-v0"
    point = shipped_point("ppo", goland.space, SHIPPED_CURRICULUM, goland.entry)
    assert (point["gamma"], point["gae_lambda"], point["n_steps"]) == (0.998, 0.98, 512)
    opts = trial_options(goland, point, tmp_path)
    trial, shipped = opts.run_config()["hyperparams"], load_hyperparams(env_id="FlutterGoland-v0")
    differ = {k: v for k, v in trial.items() if k not in ("n_timesteps", "learning_rate") and v != shipped.get(k)}
    assert differ in ({}, {"use_sde": False}) and trial["learning_rate"] in ("lin_0.0003", "lin_3e-4")
    with pytest.raises(FlutterInputError, match="has no entry 'FlutterMars-v0'; entries: FlutterSuppression-v0"):
        base_entry("ppo", "FlutterMars-v0")


def test_a_memory_or_residual_search_searches_k_or_authority_and_trains_that_law(tmp_path):
    # Reference: agents.controllers.augmented.Augmentation — a history law of k reads
    # k * m + k - 1 features, a residual law m + 1; the searched k or ε reaches the run's
    # configuration, the shipped candidate carries the option's own
    from benchmarks.studies.search import trial_options

    memory = SearchConfig(obs="partial", history=4, enqueue_shipped=True)
    assert memory.family == "ppo-partial-history" and "history" in [p.name for p in memory.space]
    assert "authority" not in [p.name for p in memory.space]
    point = shipped_point("ppo", memory.space, SHIPPED_CURRICULUM, memory.entry, {"history": 4})
    assert point["history"] == 4
    opts = trial_options(memory, {**point, "history": 6}, tmp_path)
    assert (opts.history, opts.residual) == (6, None)
    residual = SearchConfig(obs="sensors", residual="lqg-gust", authority=0.05)
    assert residual.family == "ppo-sensors-residual-lqg-gust"
    assert [p.name for p in residual.space if p.name in ("history", "authority")] == ["authority"]
    opts = trial_options(residual, {"authority": 0.1}, tmp_path)
    assert (opts.residual, opts.authority, opts.history) == ("lqg-gust", 0.1, 1)
    assert SearchConfig().family == "ppo-partial" and "history" not in [p.name for p in SearchConfig().space]
    with pytest.raises(FlutterInputError, match="residual 'lqg-gust' reads the 'sensors' observation"):
        SearchConfig(obs="partial", residual="lqg-gust")


@pytest.mark.slow
def test_a_residual_search_and_its_selection_check_run_the_law_on_its_base(tmp_path):
    from benchmarks.studies.search import selection_check

    config = SearchConfig(obs="sensors", residual="lqg-gust", authority=0.05,
                          **{**TINY, "trials": 1, "rungs": 2, "eval_episodes": 2})
    rec = run_search(config, tmp_path, progress=False)
    run = json.loads((tmp_path / "trials" / "0000" / "run" / "config.json").read_text())
    assert run["augmentation"]["residual"] == "lqg-gust"
    assert run["augmentation"]["authority"] == rec["trials"][0]["params"]["authority"]
    sel = selection_check(config, tmp_path, progress=False)
    assert sel["trials_compared"] <= 1


def test_the_pruner_compares_trials_at_the_same_rung_whatever_their_rollout_size():
    # Reference: Optuna's median pruner compares intermediate values at equal step keys only. Two
    # points with rollouts of 64 × 128 and 64 × 64 steps evaluate at 1 507 328 and 1 503 232
    # steps; keyed by the step, a third trial would be compared with one of them alone (the
    # fault that pruned the Section search's trial 4 with the best trial's survival).
    config = SearchConfig(trial_timesteps=6_000_000, rungs=4, pruner_startup=2)
    assert [search.rung_of(config, s) for s in (1507328, 1503232, 3006464, 3002368, 6012928)] == [1, 1, 2, 2, 4]
    finished = [{"params": {"gamma": 0.99}, "state": "complete", "objective": j,
                 "rungs": {str(s): j, str(2 * s): j}} for j, s in ((0.87, 1507328), (0.0, 1503232), (0.13, 1507328))]
    study = search._study(config, finished, 3)
    assert [sorted(t.intermediate_values) for t in study.trials] == [[1, 2]] * 3
    trial = study.ask()
    trial.report(0.8737, search.rung_of(config, 1507328))
    assert not trial.should_prune()  # above the median (0.13) of the three at rung 1
    trial = study.ask()
    trial.report(0.05, 1)
    assert trial.should_prune()


def test_the_selection_check_counts_by_the_selections_own_rule():
    # Reference: the selection's rule (survival, then the lower rms δ of the survivors), worked by
    # hand on four rows: a survival win, an rms win at equal survival, an rms loss, a tie at zero
    from benchmarks.studies.search_record import selection_counts

    def row(bs, fs, br, fr):
        return {"best_survival": bs, "final_survival": fs, "best_rms_delta_deg_per_mps": br,
                "final_rms_delta_deg_per_mps": fr}

    rows = [row(0.9, 0.8, 2.0, 1.0), row(0.9, 0.9, 1.0, 1.2), row(0.5, 0.5, 3.0, 2.0), row(0.0, 0.0, None, None)]
    assert selection_counts(rows) == {"survival": {"better": 1, "worse": 0, "ties": 3},
                                      "rule": {"better": 2, "worse": 1, "ties": 1}}
