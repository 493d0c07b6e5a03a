"""Bad input at the command line and the environment's API: one line naming the parameter, before any work
(the robustness issue).

Each test names the failure it pins; each failed on the code before the fix."""


import gymnasium as gym
import numpy as np
import pytest

import flutter_env  # noqa: F401
from benchmarks.cli import main
from flutter_env._validate import FlutterInputError
from flutter_env.envs.sb3 import flutter_vec_env

# -- bad input ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("text", ["{bad", "\xff\xfe", '{"x": NaN}'])
def test_a_damaged_aggregate_is_one_line_naming_the_file(capsys, tmp_path, text):
    # Reference: the contract of flutter_env.records.files.read_json (strict, UTF-8 JSON or one
    # line naming the file), on the file a user hands promote
    (tmp_path / "sweep").mkdir()
    (tmp_path / "sweep" / "aggregate.json").write_bytes(text.encode("latin-1"))
    assert main(["promote", "--sweep", str(tmp_path / "sweep"), "--family", "ppo-partial", "--to",
                 str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip()
    assert "aggregate.json: not a JSON file" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "p").exists()


def test_out_that_is_a_file_is_one_line(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    assert main(["run", "--quick", "--out", str(f)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


@pytest.mark.parametrize("kwargs, needle", [
    ({"lqr_Q": np.full((15, 15), np.nan), "reward": "lqr"}, "lqr_Q must be a finite square matrix"),
    ({"sensors": [(0.5, 1.5)], "observation": "sensors"}, "span fraction must lie in"),
    ({"sensors": [], "observation": "sensors"}, "at least one"),
    ({"divergence_tip": 1e-200}, "divergence_tip must lie in"),
    ({"limits": (1e200, 1e200)}, "position limit must lie in"),
    ({"mach": 0.0}, "mach must lie in \\[0.05, 1\\)"),
    ({"bogus": 1}, "unknown environment argument"),
])
def test_bad_environment_arguments(kwargs, needle):
    with pytest.raises(FlutterInputError, match=needle):
        gym.make("FlutterSuppression-v0", **kwargs)


def test_bad_episode_limit_reset_option_and_actions():
    with pytest.raises(FlutterInputError, match="max_episode_steps must be an integer >= 1"):
        flutter_vec_env(2, max_episode_steps=0)
    env = gym.make("FlutterSuppression-v0")
    with pytest.raises(FlutterInputError, match="outside this environment's Mach 0.9.*Choice"):
        env.reset(seed=0, options={"mach": 0.7})
    env.reset(seed=0)
    for bad in (None, "0.5", True, 1j, np.array([0.1, 0.2])):
        with pytest.raises(ValueError, match="action must"):
            env.step(bad)
    venv = flutter_vec_env(3, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match="copy 1"):
        venv.step(np.array([[0.0], [np.nan], [0.0]], dtype=np.float32))


@pytest.mark.parametrize("argv, needle", [
    (["train", "--n-envs", "0"], "n_envs must be an integer >= 1"),
    (["train", "--timesteps", "-5"], "timesteps must be an integer >= 1"),
    (["run", "--jobs", "-1"], "jobs must be an integer >= 1"),
    (["evaluate", "--duration", "0"], "duration must be > 0"),
    (["evaluate", "--duration", "nan"], "duration must be finite"),
    (["flutter", "--set", "n_span=abc"], "n_span must be int"),
    (["flutter", "--set", "name=x"], "name cannot be overridden"),
    (["evaluate", "--env-kwarg", "bogus=1", "--episodes", "1"], "unknown environment argument"),
    (["evaluate", "--mach", "0"], "mach must lie in [0.05, 1)"),
    (["flutter", "--wing", "newsom-air", "--mach", "0.3"], "no flutter exists in the searched range"),
    (["evaluate", "--env-kwarg", "wing=5", "--episodes", "1"], "wing must be a wing name"),
    (["sweep", "--timesteps", "ppo=inf", "--seeds", "1"], "STEPS an integer >= 1"),
    (["sweep", "--timesteps", "ppo=0", "--seeds", "1"], "STEPS must be an integer >= 1"),
    (["run", "--controllers", ""], "--controllers needs at least one name"),
    (["run", "--controllers", ",", "--quick"], "--controllers needs at least one name"),
    (["tasks", "--tasks", "FlutterNope-v0"], "unknown task 'FlutterNope-v0'"),
    (["train", "--task", "FlutterNope-v0"], "unknown task 'FlutterNope-v0'"),
    (["evaluate", "--controller", "statespace:/nonexistent/k.mat"], "statespace file not found"),
    (["submit", "/nonexistent/k.npz", "--name", "x"], "statespace file not found"),
    (["submit", "/nonexistent/k.npz", "--name", "x", "--episodes", "0"], "episodes must be an integer >= 1"),
    (["submit", "/nonexistent/k.npz", "--name", "x", "--duration", "0"], "duration must be > 0"),
    (["tasks", "--tasks", ""], "--tasks needs at least one task id"),
    (["tasks", "--tasks", "FlutterGoland-v0,FlutterGoland-v0"], "lists a task twice"),
    (["run", "--quick", "--controllers", "lqr-partial,lqr-partial"], "more than once"),
    (["evaluate", "--duration", "1e9"], "valid range (0, 3600]"),
    (["evaluate", "--episodes", "10000000000"], "episodes must be an integer in [0, 100000]"),
    (["gust", "--band-factor", "1e9"], "valid range (0, 50]"),
    (["sweep", "--seeds", "1000000000"], "seeds must be an integer in [1, 1000]"),
    (["train", "--n-envs", "10000000000"], "n_envs must be an integer in [1, 4096]"),
    (["evaluate", "--env-kwarg", "dt=1e-7", "--episodes", "1"], "dt must lie in [1e-05, 0.1] s"),
])
def test_cli_bad_options_one_line_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err


def test_fuzz_cli_options_never_traceback(capsys, tmp_path, monkeypatch):
    # random bad values for every numeric option of every command: exit 2, one line, before
    # any work (the work itself is replaced by a tripwire)
    import agents.learners.train as train_mod
    import benchmarks.measure.evaluate as evaluate_mod
    import benchmarks.studies.suite as suite_mod

    def tripwire(*a, **k):
        raise AssertionError("a bad value reached the work")

    for mod, name in ((train_mod, "train"), (evaluate_mod, "evaluate_cell"), (suite_mod, "run_suite")):
        monkeypatch.setattr(mod, name, tripwire)
    monkeypatch.chdir(tmp_path)
    rng = np.random.default_rng(0)
    options = {"evaluate": ["--mach", "--qbar-ratio", "--episodes", "--duration", "--seed", "--gust-intensity"],
               "train": ["--timesteps", "--seed", "--n-envs", "--eval-every", "--eval-episodes", "--eval-duration",
                         "--checkpoint-every", "--checkpoint-seconds"],
               "run": ["--jobs", "--episodes", "--duration", "--seed", "--machs", "--qbar-ratios",
                       "--gust-intensities"],
               "gust": ["--mach", "--gust-intensity", "--scale", "--band-factor"],
               "flutter": ["--mach", "--density", "--velocity"]}
    bad = ["-1", "0", "nan", "inf", "-inf", "abc", "", "1e400", "-0", "1,2,x", "2.5e-400"]
    for _ in range(60):
        cmd = str(rng.choice(list(options)))
        opt = str(rng.choice(options[cmd]))
        val = str(rng.choice(bad))
        if (opt == "--seed" or (cmd == "evaluate" and opt == "--episodes")) and val in ("0", "-0"):
            continue  # valid values
        if cmd in ("flutter", "gust") and opt == "--mach" and val in ("0", "-0", "2.5e-400"):
            continue
        argv = [cmd, f"{opt}={val}"] + (["--episodes", "1"] if cmd == "evaluate" and opt != "--episodes" else [])
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc == 2, (argv, rc, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, (argv, err)


def test_fuzz_environment_arguments_clear_errors():
    rng = np.random.default_rng(1)
    names = ["mach", "qbar_ratio", "gust_intensity", "gust_scale", "dt", "actuator_lag", "divergence_tip",
             "divergence_penalty", "initial_tip", "lqr_R", "max_steps"]
    bad = [-1.0, float("nan"), float("inf"), "abc", None, [], 0.0, 1e300, -1e-300]
    for _ in range(50):
        name, val = str(rng.choice(names)), bad[int(rng.integers(len(bad)))]
        try:
            gym.make("FlutterSuppression-v0", **{name: val})
        except FlutterInputError as exc:
            assert name.split("_")[0] in str(exc) or "max_episode_steps" in str(exc), (name, val, exc)
        except Exception as exc:  # noqa: BLE001
            pytest.fail(f"{name}={val!r}: {type(exc).__name__}: {exc}")
