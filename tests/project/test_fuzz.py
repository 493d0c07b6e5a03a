"""Crafted inputs, as a careless user or an attacker would hand them: each is refused before any
work, in one line (a FlutterInputError, a subclass of the matching built-in type), within a
bounded memory (tracemalloc's peak)."""

import tracemalloc

import pytest

from agents.learners.algorithms import get_algorithm
from agents.learners.run_config import load_hyperparams
from flutter_env._validate import FlutterInputError

get_algorithm("ppo").load_class()  # imported before any memory is traced

_BASE = """FlutterSuppression-v0:
  n_envs: 8
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  n_steps: 128
  batch_size: 256
  learning_rate: lin_3e-4
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
"""

_LAUGHS = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(9))


def _replace(key, value):
    lines = [ln for ln in _BASE.splitlines() if not ln.strip().startswith(f"{key}:")]
    return "\n".join(lines + [f"  {key}: {value}"]) + "\n"


@pytest.mark.parametrize("text, message", [
    (_LAUGHS + _BASE, "anchors and aliases are refused"),
    (_BASE + "  learnin_rate: 3.0e-4\n", "unknown hyperparameter.s. learnin_rate for ppo"),
    (_replace("learning_rate", "lin_abc"), "learning_rate must be a number > 0 or 'lin_X'"),
    (_replace("learning_rate", "-1.0"), "learning_rate"),
    (_replace("n_steps", "0"), r"n_steps.*\[1, 100000\]"),
    (_replace("batch_size", "'256'"), "batch_size must be an integer"),
    (_replace("n_envs", "1.0e+10"), r"n_envs.*\[1, 4096\]"),
    (_replace("policy", "'stable_baselines3.common.policies.ActorCriticPolicy'"), "policy must be one of"),
    (_replace("policy_kwargs", "\"dict(features_extractor_class='FlattenExtractor')\""),
     "unsupported key.s. features_extractor_class"),
    (_replace("policy_kwargs", "\"dict(net_arch=[10000000, 10000000])\""), r"net_arch width.*\[1, 4096\]"),
    (_replace("policy_kwargs", "\"__import__('os').system('touch /tmp/x')\""), "policy_kwargs may hold only"),
    (_BASE + "  gamma: !!python/object/apply:os.system ['true']\n", "not valid YAML"),
    ("FlutterSuppression-v0: 5\n", "has no entry for 'FlutterSuppression-v0'"),
    ("[" * 50000 + "]" * 50000, "nested deeper than 32 levels"),
])
def test_a_crafted_hyperparameter_file_is_one_line_before_work(tmp_path, text, message):
    # Reference: PyYAML's safe loader with anchors refused, stable-baselines3's constructor
    # signatures (unknown keys) and the declared ranges (zoo_yaml.HYPERPARAM_RANGES)
    p = tmp_path / "hp.yml"
    p.write_text(text)
    tracemalloc.start()
    try:
        with pytest.raises(FlutterInputError, match=message) as e:
            load_hyperparams(p, algo="ppo")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "\n" not in str(e.value) and isinstance(e.value, ValueError) and peak < 200e6, (str(e.value), peak)


def test_the_shipped_hyperparameter_files_pass_the_checks():
    # Reference: the same checks on every YAML the project ships (they must not refuse its own)
    from agents.learners.algorithms import ALGORITHMS, HYPERPARAMS_DIR
    from agents.learners.zoo_yaml import read_yaml

    for algo in ALGORITHMS:
        path = get_algorithm(algo).hyperparams
        for env_id in read_yaml(path):  # every per-task entry too
            assert load_hyperparams(path, env_id=env_id, algo=algo)["policy_kwargs"]["net_arch"]
    assert load_hyperparams(HYPERPARAMS_DIR / "sac_fast.yml", algo="sac")["batch_size"] == 512


def test_a_run_on_a_tier_wing_reads_that_tasks_entry():
    """rl-zoo keys entries by environment id: a run on the Goland wing reads FlutterGoland-v0's
    (its 1-s discount horizon), every other run FlutterSuppression-v0's."""
    from agents.learners.run_config import TrainConfig
    from flutter_env.tasks import task

    goland = TrainConfig(env_kwargs=task("FlutterGoland-v0").kwargs).run_config()
    assert goland["hyperparams_entry"] == "FlutterGoland-v0" and goland["hyperparams"]["gamma"] == 0.998
    section = TrainConfig(env_kwargs=task("FlutterSection-v0").kwargs).run_config()
    assert section["hyperparams_entry"] == "FlutterSuppression-v0" and section["hyperparams"]["gamma"] == 0.99


def test_a_crafted_config_is_one_line_on_the_command_line(tmp_path, capsys):
    from benchmarks.cli import main

    p = tmp_path / "hp.yml"
    p.write_text(_LAUGHS + _BASE)
    assert main(["train", "--config", str(p), "--timesteps", "1000", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert "anchors and aliases are refused" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "run").exists()


def test_a_run_above_its_env_step_budget_is_one_line_before_work(tmp_path, capsys):
    """100 000 episodes x 600 s a cell: 9.4e12 env steps, refused by the estimate (the grid's
    task count times each task's full-length steps, benchmarks.studies.suite.task_work) before any folder
    or worker exists."""
    from benchmarks.cli import main

    out = tmp_path / "bench"
    assert main(["run", "--episodes", "100000", "--duration", "600", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "9.36e+12 env steps (26 tasks)" in err and "--max-env-steps" in err and len(err.splitlines()) == 1, err
    assert not out.exists()


@pytest.mark.parametrize("kwargs, builtin, message", [
    ({"qbar": 1e30}, ValueError, r"qbar must lie in \(0, 1e\+06\] Pa"),
    ({"dt": 1e-300}, ValueError, r"dt must lie in \[1e-05, 0.1\] s"),
    ({"max_steps": 10**12}, ValueError, r"max_episode_steps must be an integer in \[1, 10000000\]"),
    ({"mach": "0.9"}, TypeError, "mach must be a real number"),
    ({"mach": 1e-300}, ValueError, r"mach must lie in \[0.05, 1\)"),
    ({"observation": 5}, TypeError, "observation must be one of"),
    ({"frameskip": 2}, TypeError, "got an unexpected keyword argument 'frameskip'"),
    ({"qbar_ratio": float("nan")}, ValueError, "qbar_ratio must be finite"),
])
def test_a_bad_environment_argument_is_the_matching_builtin_error(kwargs, builtin, message):
    # Reference: Python's own conventions (TypeError for a type, ValueError for a value), and the
    # declared ranges of flutter_env.config
    import gymnasium as gym

    import flutter_env  # noqa: F401 (registers the ids)

    with pytest.raises(builtin, match=message) as e:
        gym.make("FlutterSuppression-v0", **kwargs)
    assert isinstance(e.value, FlutterInputError) or isinstance(e.value.__cause__, FlutterInputError)


@pytest.mark.parametrize("num_envs, builtin", [(10**8, ValueError), (0, ValueError), ("3", TypeError)])
def test_a_bad_number_of_copies_is_refused_before_any_allocation(num_envs, builtin):
    import gymnasium as gym

    import flutter_env  # noqa: F401

    tracemalloc.start()
    try:
        with pytest.raises(builtin, match="num_envs must be an integer"):
            gym.make_vec("FlutterSuppression-v0", num_envs=num_envs)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200e6, peak


def test_step_refuses_what_is_not_a_command_and_a_step_after_the_end():
    # Reference: Gymnasium's contract (step after termination is undefined: refused here, a
    # RuntimeError); an action of 1e300 or NaN is an error, one of 2 is clipped and counted
    import gymnasium as gym
    import numpy as np

    import flutter_env  # noqa: F401

    env = gym.make("FlutterSuppression-v0").unwrapped
    env.reset(seed=0)
    for bad in (1e300, np.nan, -np.inf):
        with pytest.raises(ValueError, match="action must be finite and within"):
            env.step(np.array([bad]))
    assert env.step(np.array([2.0]))[4]["action_clipped"]
    with pytest.raises(TypeError, match="options must be a mapping"):
        env.reset(options=5)
    env.reset(seed=0)
    while not any(env.step(np.zeros(1))[2:4]):
        pass
    with pytest.raises(RuntimeError, match=r"after the episode ended.*call reset\(\)"):
        env.step(np.zeros(1))
    env.reset(seed=0)
    env.step(np.zeros(1))  # a reset clears it


def test_written_policy_files_take_the_users_mode(tmp_path):
    # Reference: the process's umask (0666 & ~umask for a file): safetensors itself writes 0600,
    # which would leave a policy folder handed to another user unreadable
    import os

    from agents.controllers.learned import load_learned
    from agents.controllers.policy_files import write_policy_folder
    from agents.controllers.registry import policy_path

    pol = load_learned(policy_path("ppo-partial"))
    norm = {"mean": pol.obs_mean.tolist(), "var": pol.obs_var.tolist(), "epsilon": pol.epsilon,
            "clip_obs": pol.clip_obs}
    old = os.umask(0o022)
    try:
        write_policy_folder(tmp_path / "p", pol.policy, "ppo", "MlpPolicy", {"net_arch": [64, 64]}, norm, {})
    finally:
        os.umask(old)
    modes = {f.name: f.stat().st_mode & 0o777 for f in (tmp_path / "p").iterdir()}
    assert set(modes.values()) == {0o644}, modes


@pytest.mark.parametrize("command", [["describe"], ["gust"], ["paper"], ["tasks", "--tasks", "FlutterSection-v0"],
                                     ["run", "--quick"], ["sweep"], ["split-design"], ["search"], ["train"]])
@pytest.mark.parametrize("where", ["file", "under-file", "symlink"])
def test_every_command_refuses_an_out_that_is_not_a_folder(tmp_path, capsys, command, where):
    """One output-folder rule (benchmarks.cli.args.check_out_folder): a file, a path under a file
    or a symbolic link as --out is one line before any work, and nothing is written."""
    from benchmarks.cli import main

    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "precious.txt").write_text("hi")
    (tmp_path / "link").symlink_to(tmp_path / "keep")
    out = {"file": tmp_path / "keep" / "precious.txt", "under-file": tmp_path / "keep" / "precious.txt" / "sub",
           "symlink": tmp_path / "link"}[where]
    assert main(command + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(out) in err, err
    assert sorted(p.name for p in (tmp_path / "keep").iterdir()) == ["precious.txt"]
    assert (tmp_path / "keep" / "precious.txt").read_text() == "hi"


def test_force_replaces_only_a_run_folder(tmp_path, capsys):
    """``train --force`` deletes a folder only where it is a training run's (agents.learners.train.RUN_ENTRIES)."""
    from benchmarks.cli import main

    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("years of work")
    assert main(["train", "--timesteps", "1000", "--force", "--no-progress", "--out", str(tmp_path / "mine")]) == 2
    assert "not a training run's" in capsys.readouterr().err
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "years of work"


def test_a_loop_delay_on_the_command_line_is_a_count_of_steps():
    """``--env-kwarg loop_delay=2`` and ``loop_delay=0|1|2`` (robust training's draw) reach the
    environment as integers of steps, which is what it takes; 1.5 steps stays refused."""
    from benchmarks.cli.args import env_kwargs_arg
    from flutter_env.config import EnvConfig

    assert env_kwargs_arg(["loop_delay=2"]) == {"loop_delay": 2}
    drawn = env_kwargs_arg(["loop_delay=0|1|2", "mach=0.7|0.9"])
    assert drawn == {"loop_delay": [0, 1, 2], "mach": [0.7, 0.9]}
    EnvConfig.from_kwargs(**drawn)
    with pytest.raises(FlutterInputError, match="loop_delay must be an integer"):
        EnvConfig.from_kwargs(**env_kwargs_arg(["loop_delay=1.5"]))


@pytest.mark.parametrize("argv, message", [
    (["flutter", "--sweep", "density", "--density", "1.0"], "--density is what a --sweep density varies"),
    (["flutter", "--density", "1.0", "--velocity", "200"], "a sweep holds one of them"),
    (["train", "--obs", "partial", "--env-kwarg", "observation=full", "--timesteps", "10"],
     "contradicts --obs partial"),
    (["sweep", "--no-curriculum", "--curriculum", "1.5:0.5"], "not allowed with argument --no-curriculum"),
    (["sweep", "--families", "ppo:partial,ppo:partial"], "ppo:partial more than once"),
    (["sweep", "--algos", "ppo,ppo"], "ppo listed more than once"),
])
def test_contradictory_or_ignored_options_are_refused_not_reinterpreted(tmp_path, capsys, argv, message):
    from benchmarks.cli import main

    assert main(argv + (["--out", str(tmp_path / "o")] if argv[0] in ("train", "sweep") else [])) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, message", [
    (["evaluate", "--controller", "lqr-partial", "--mach", "1e-300"], "mach must lie in [0.05, 1), got 1e-300"),
    (["flutter", "--wing", "newsom", "--mach", "1e-300"], "velocity must lie in [0.1, 3000] m/s"),
    (["flutter", "--wing", "goland-dlm", "--density", "1e-300", "--sweep", "velocity"], None),
])
def test_a_vanishing_flight_condition_is_one_line(capsys, argv, message):
    # Reference: the flow's declared ranges (a Mach number whose airspeed squared underflows
    # divided by zero before it was checked)
    from benchmarks.cli import main

    code = main(argv)
    err = capsys.readouterr().err.strip()
    if message is None:  # a tiny but representable density: flutter is found or refused in one line
        assert code in (0, 2) and (code == 0 or len(err.splitlines()) == 1), err
        return
    assert code == 2 and message in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("module, argv, message", [
    ("optuna", ["search", "--trials", "1"], "the 'search' extra"),
    ("sb3_contrib", ["train", "--algo", "recurrent-ppo", "--obs", "sensors", "--timesteps", "10"],
     "needs sb3-contrib: pip install sb3-contrib"),
])
def test_a_missing_optional_package_is_one_line_naming_it(tmp_path, capsys, monkeypatch, module, argv, message):
    from benchmarks.cli import main

    monkeypatch.setitem(__import__("sys").modules, module, None)  # the import fails, as where it is not installed
    assert main(argv + ["--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_submit_names_a_results_folder_that_holds_no_verdict(tmp_path, capsys):
    from benchmarks.cli import main

    assert main(["submit", str(tmp_path / "k.npz"), "--name", "mine", "--results", str(tmp_path / "none"),
                 "--out", str(tmp_path / "card")]) == 2
    err = capsys.readouterr().err.strip()
    assert "--results" in err and "no evaluations/ folder" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "card").exists()


@pytest.mark.parametrize("version", [99, -1, "1", True, 1.5])
def test_a_record_of_an_unknown_schema_version_is_one_line(tmp_path, version, capsys):
    # Reference: the schema version this code writes (flutter_env.records.files.SCHEMA_VERSION):
    # a ladder record claiming another is refused by name before any comparison is made
    import json

    from benchmarks.cli import main
    from flutter_env.records.files import SCHEMA_VERSION, read_record

    p = tmp_path / "ladder.json"
    p.write_text(json.dumps({"schema_version": version, "rows": []}))
    with pytest.raises(FlutterInputError, match=rf"schema_version {version!r} is not one this code reads "
                                                rf"\(valid: 0 to {SCHEMA_VERSION}\)"):
        read_record(p)
    assert main(["compare", "--pair", "lqg-gust", "ppo-partial", "--ladder", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "schema_version" in err


def test_a_record_written_today_carries_its_version_and_reads_back(tmp_path):
    # Reference: the writer and the reader of flutter_env.records.files: the version first, the
    # record unchanged; a record without one predates the field (version 0) and still reads
    import json

    from flutter_env.records.files import SCHEMA_VERSION, read_record, write_record

    write_record(tmp_path / "r.json", {"rows": [1, 2]})
    text = (tmp_path / "r.json").read_text()
    assert text.startswith('{\n "schema_version": ') and read_record(tmp_path / "r.json") == {
        "schema_version": SCHEMA_VERSION, "rows": [1, 2]}
    (tmp_path / "old.json").write_text(json.dumps({"rows": []}))
    assert read_record(tmp_path / "old.json") == {"rows": []}


def test_old_result_keys_are_read_as_todays(tmp_path):
    # Reference: flutter_env.records.files.LEGACY_KEYS, the one mapping of earlier result keys:
    # a stability record of the earlier generation reads with today's names at any depth
    import json

    from flutter_env.records.files import read_record

    (tmp_path / "s.json").write_text(json.dumps({"rows": [{"linearised": {"robust_mil_ratio": 1.4,
                                                                          "robust_disk_ratio": None}}]}))
    row = read_record(tmp_path / "s.json")["rows"][0]["linearised"]
    assert row == {"robust_mil_boundary_ratio": 1.4, "robust_disk_boundary_ratio": None}


def _typed_options():
    """(command, option, its type function) of every option of every command that parses a value."""
    from benchmarks.cli import build_parser

    out = []
    for command, sp in build_parser()._subparsers._group_actions[0].choices.items():
        for a in sp._actions:
            if a.option_strings and callable(a.type) and a.help != "==SUPPRESS==":
                out.append((command, a.option_strings[0], a.type))
    return out


TYPED = _typed_options()
BAD_TEXT = ["-1", "0", "-0", "nan", "NaN", "inf", "-inf", "abc", "", " ", "1e400", "2.5e-400", "1e12", "1,2,x",
            "1:", ":2", "2:1", "1e9:1e10", "0x10", "1_0", "\x00", "é", "[1]", "--"]


def test_every_option_that_parses_a_value_is_audited():
    # Reference: the parser itself; the audit below covers every such option, not a hand list
    assert len(TYPED) >= 40 and {c for c, _, _ in TYPED} >= {"run", "train", "evaluate", "sweep", "search", "submit"}


@pytest.mark.parametrize("command, option, parse", TYPED, ids=[f"{c} {o}" for c, o, _ in TYPED])
def test_a_bad_value_of_any_option_is_refused_in_one_line(command, option, parse):
    # Every option's parser, on text a careless user or an attacker types: a value, or a
    # one-line refusal in argparse's or the project's wording (never another exception, never
    # a NaN or an infinity accepted silently)
    import argparse
    import math

    for text in BAD_TEXT:
        try:
            value = parse(text)
        except (argparse.ArgumentTypeError, FlutterInputError, ValueError) as exc:
            assert str(exc).strip() and "\n" not in str(exc).strip(), (command, option, text, exc)
            continue
        for v in value if isinstance(value, (tuple, list)) else [value]:
            if isinstance(v, float):
                assert math.isfinite(v), (command, option, text, value)
