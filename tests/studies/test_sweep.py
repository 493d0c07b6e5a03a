"""The seed sweep: train, judge on the test split, aggregate; resumable; bad input refused.

References: the shipped test split's schema (load_split), and the sweep's own contract (a
finished run and a written evaluation are not redone; the aggregate is a function of the
evaluations alone).
"""

import json
from dataclasses import replace

import pytest

from benchmarks.measure.split import SPLIT_PATH, load_split
from benchmarks.studies.sweep import run_sweep
from benchmarks.studies.sweep_config import SweepConfig
from flutter_env._validate import FlutterInputError

SMALL = {"version": 1, "episodes": 2, "duration_s": 0.4, "seed": 70000,
         "conditions": [{"name": "a", "mach": 0.9, "qbar_ratio": 1.2, "gust_intensity": 1.0, "env": {}},
                        {"name": "b", "mach": 0.9, "qbar_ratio": 0.8, "gust_intensity": 1.0,
                         "env": {"actuator_lag": 0.01}}]}


def test_split_is_a_list_of_environment_configs_and_round_trips(tmp_path):
    # Reference: the file itself (its JSON form back, through pickle as an executor sends it)
    import pickle

    from flutter_env.config import EnvConfig

    p = tmp_path / "split.json"
    p.write_text(json.dumps(SMALL))
    split = load_split(p)
    assert all(isinstance(c.env, EnvConfig) for c in split.conditions)
    assert split.conditions[1].config("sensors").actuator_lag == 0.01
    assert pickle.loads(pickle.dumps(split)).to_json() == split.to_json()
    assert {k: v for k, v in split.to_json().items() if k in SMALL} == SMALL
    assert split.only("b").names == ("b",)
    with pytest.raises(FlutterInputError, match="no condition"):
        split.only("zz")


def test_shipped_split_is_valid_and_held_out():
    split = load_split(SPLIT_PATH)
    names = split.names
    assert len(names) == len(set(names)) >= 8
    machs = {c.env.mach for c in split.conditions}
    assert 0.95 in machs and 0.8 in machs  # outside and inside the training range
    assert any(c.env.qbar_ratio > 2.0 for c in split.conditions)


@pytest.mark.slow
def test_tiny_sweep_and_resume(tmp_path):
    sp = tmp_path / "split.json"
    sp.write_text(json.dumps(SMALL))
    out = tmp_path / "sweep"
    cfg = SweepConfig(("ppo",), ("partial",), 2, timesteps=512, n_envs=2, split_path=sp, n_resamples=200)
    agg = run_sweep(cfg, out, progress=False)
    fam = agg["families"]["ppo-partial"]
    assert len(fam["runs"]) == 2 and "lqr-partial" in fam["probability_of_improvement"]
    assert (out / "report.md").is_file() and (out / "profile.png").stat().st_size > 0
    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*.json") if "runs" in p.parts or "evaluations" in p.parts}
    again = run_sweep(cfg, out, progress=False)
    assert json.loads((out / "sweep.json").read_text()) == {"schema_version": 1, **cfg.to_json()}  # recorded
    assert again["families"] == agg["families"]
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items())  # nothing retrained or re-evaluated
    # a rerun with other settings is refused, never a silent reuse of the old runs or evaluations
    with pytest.raises(FlutterInputError, match=r"trained with other settings: timesteps 512 \(this sweep: 1024\)"):
        run_sweep(replace(cfg, timesteps=1024, n_resamples=2000), out, progress=False)
    with pytest.raises(FlutterInputError, match=r"made with other settings: episodes 2 \(this run: 3\)"):
        run_sweep(replace(cfg, episodes=3, n_resamples=2000), out, progress=False)
    # the family's median seed by validation score, promoted to a policy folder that loads as a law
    from agents.controllers.learned import load_learned
    from benchmarks.studies.seeds import promote

    assert agg["median_seed"]["ppo-partial"]["run"] in fam["runs"]
    info = promote(out, "ppo-partial", tmp_path / "policy")
    assert info["run"] == agg["median_seed"]["ppo-partial"]["run"]
    assert load_learned(tmp_path / "policy", "promoted").observation == "partial"
    with pytest.raises(FlutterInputError, match="family"):
        promote(out, "sac-partial", tmp_path / "other")


def test_median_seed_is_chosen_by_validation_score(tmp_path):
    # Reference: the order written into each run's best_score.json (survival, then -rms δ, then return)
    from benchmarks.studies.seeds import median_seeds

    scores = {"r0": ([0.5, -4.0], 10.0), "r1": ([1.0, -5.0], 1.0), "r2": ([0.0, None], 50.0),
              "r3": ([1.0, -4.2], 2.0), "r4": ([0.5, -4.0], 11.0)}
    for r, (sc, ret) in scores.items():
        (tmp_path / "runs" / r).mkdir(parents=True)
        (tmp_path / "runs" / r / "best_score.json").write_text(
            json.dumps({"score": sc, "evaluation": {"mean_return": ret}}))
    med = median_seeds(tmp_path, {"fam": list(scores)})["fam"]
    assert med["ranking_by_validation"] == ["r2", "r0", "r4", "r1", "r3"]
    assert med["run"] == "r4"
    # runs whose curriculum never widened (no best/): their last periodic evaluation, that of the
    # final weights the sweep judges, on the same records; no evaluation at all ranks last
    last = {"s0": [(0.2, 5.0, 1.0), (0.6, 5.5, 3.0)], "s1": [(0.5, 5.0, 2.0)], "s2": [(0.6, 5.2, 4.0)], "s3": [],
            "s4": [(0.9, 6.0, 0.0), (0.1, None, 0.0)]}
    for r, rows in last.items():
        (tmp_path / "runs" / r).mkdir(parents=True)
        (tmp_path / "runs" / r / "evaluations.jsonl").write_text("".join(
            json.dumps({"survival_rate": s, "td_rms_delta_deg_per_mps": d, "mean_return": m}) + "\n"
            for s, d, m in rows))
    med = median_seeds(tmp_path, {"fam": list(last)})["fam"]
    assert med["ranking_by_validation"] == ["s3", "s4", "s1", "s0", "s2"] and med["run"] == "s1"


@pytest.mark.parametrize("kw,match", [({"seeds": 0}, "seeds"), ({"algos": ["dqn"]}, "algorithm"),
                                      ({"observations": ["pixels"]}, "observation"),
                                      ({"timesteps": {"ppo": 0}}, "timesteps for ppo"),
                                      ({"pairs": [("ppo", "pixels")]}, "observation"),
                                      ({"algos": ["ppo", "sac"], "config": "agents/hyperparams/ppo.yml"},
                                       "one YAML serves one algorithm; this sweep trains ppo, sac"),
                                      ({"config": "agents/hyperparams/sac.yml"}, "unknown hyperparameter"),
                                      ({"config": "no-such.yml"}, "config file not found: no-such.yml")])
def test_bad_sweep_input_refused_before_training(tmp_path, kw, match):
    args = {"algos": ["ppo"], "observations": ["partial"], "seeds": 1}
    args.update(kw)
    with pytest.raises(FlutterInputError, match=match):
        run_sweep(SweepConfig(**args), tmp_path / "s")
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("edit,match", [({"version": 5}, "must be one of 1, 2, 3, 4, got 5"),
                                        ({"episodes": 0}, "episodes"),
                                        ({"conditions": [{"name": "x", "mach": 1.2, "qbar_ratio": 1.5,
                                                          "gust_intensity": 1.0}]}, "mach"),
                                        ({"conditions": [SMALL["conditions"][0]] * 2}, "unique name"),
                                        ({"conditions": [{**SMALL["conditions"][0], "env": {"observation": "full"}}]},
                                         "observation"),
                                        ({"conditions": [{**SMALL["conditions"][0], "env": {"authority": 20.0}}]},
                                         "authority must lie in")])
def test_bad_split_file(tmp_path, edit, match):
    p = tmp_path / "split.json"
    p.write_text(json.dumps({**SMALL, **edit}))
    with pytest.raises(FlutterInputError, match=match):
        load_split(p)


def test_a_sweeps_config_is_every_runs_hyperparameters():
    # Reference: the search's trial YAML itself (what `train --config` reads); without --config a
    # run reads its algorithm's shipped YAML
    from agents.learners.run_config import load_hyperparams
    from benchmarks.studies.sweep import training_jobs

    trial = "results/search/ppo-paper-curriculum-shipped/trials/0006/hyperparams.yml"
    def read(job) -> dict:
        cfg = job.options.run_config()
        return {**cfg["hyperparams"], "policy_kwargs": cfg["policy_kwargs"]}

    _, jobs = training_jobs(SweepConfig(seeds=2, config=trial), "out")
    assert [j.options.config for j in jobs] == [trial, trial]
    assert all(read(j) == load_hyperparams(trial) for j in jobs)
    assert read(jobs[0])["n_epochs"] == 9 and read(jobs[0])["policy_kwargs"]["log_std_init"] < -0.88
    _, plain = training_jobs(SweepConfig(seeds=1), "out")
    assert plain[0].options.config is None and read(plain[0]) == load_hyperparams()


def test_a_sweep_at_the_design_point_trains_what_the_shipped_design_point_runs_trained(capsys):
    # Reference: the shipped ppo-full's own config.json (`flutter-bench train --obs full`, the
    # environment's defaults: the design point, no curriculum)
    from benchmarks.cli import main
    from benchmarks.studies.sweep import training_jobs

    shipped = json.loads(open("agents/policies/ppo-full/config.json").read())
    _, jobs = training_jobs(SweepConfig(pairs=(("ppo", "full"),), seeds=1, train_env={}, curriculum=None), "out")
    cfg = jobs[0].options.run_config()
    assert cfg["env_kwargs"] == shipped["env_kwargs"] and cfg["curriculum"] is None
    for extra in (["--curriculum", "1.5:0.5"], ["--train-qbar-ratio", "1.0:1.5"]):
        assert main(["sweep", "--train-at-design-point", *extra, "--out", "unused"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"leave out {extra[0]}" in err[0]
