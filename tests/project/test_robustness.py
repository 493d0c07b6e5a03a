"""Untrusted files, lost work, crashes and bad input (the robustness issue).

Each test names the failure it pins; each failed on the code before the fix."""

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import flutter_env  # noqa: F401
from agents.controllers.learned import load_learned
from agents.learners.checkpoint import load_checkpoint
from agents.learners.train import train
from agents.learners.zoo_yaml import policy_kwargs_data
from benchmarks.cli import main
from benchmarks.studies.grid import Grid
from benchmarks.studies.suite import TASK_KINDS, SuiteError, run_suite, tasks
from flutter_env._validate import FlutterInputError
from flutter_env.envs.sb3 import flutter_vec_env
from flutter_env.records.cache import cached_array, key_of

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "agents" / "policies" / "ppo-partial"
TINY = """
FlutterSuppression-v0:
  n_envs: 4
  n_timesteps: 3072
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 256
  n_epochs: 2
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[16, 16], log_std_init=-1.5, activation_fn=nn.Tanh)"
"""


class _Payload:
    """Unpickling this writes a marker file: proof that a loader ran code."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (Path.write_text, (Path(self.marker), "pwned"))


# -- security: a file a user is handed must not run code ----------------------------------------

def test_policy_folder_with_pickled_model_zip_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "marker"
    folder = tmp_path / "evil"
    folder.mkdir()
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("data", json.dumps({"policy_class": {":serialized:": pickle.dumps(_Payload(marker)).hex()}}))
        z.writestr("policy.pth", pickle.dumps(_Payload(marker)))
    with pytest.raises(FlutterInputError, match="pickles and are not loaded"):
        load_learned(folder)
    # the converter reads only JSON and a weights-only state dict: the payload is refused too
    from agents.controllers.policy_files import convert_sb3_zip

    (folder / "normalization.json").write_text("{}")
    with pytest.raises(FlutterInputError, match="weights only"):
        convert_sb3_zip(folder)
    assert not marker.exists()
    assert main(["evaluate", "--controller", f"ppo:{folder}", "--episodes", "1"]) == 2
    assert not marker.exists()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("robust")
    cfg = root / "tiny.yml"
    cfg.write_text(TINY)
    kw = dict(obs="partial", seed=5, config=cfg, eval_every=1024, eval_episodes=2, eval_duration=0.4,
              checkpoint_every=512, progress=False)
    full = train(out=root / "full", **kw)
    return root, kw, full


def test_checkpoint_with_crafted_pickle_is_refused_without_running_it(tiny_run, tmp_path):
    import hashlib

    root, _, _ = tiny_run
    run = tmp_path / "run"
    shutil.copytree(root / "full", run)
    marker = tmp_path / "marker"
    for gen in ("checkpoint", "checkpoint.prev"):
        if not (run / gen).exists():
            continue
        opt = run / gen / "optimizer.pt"
        opt.write_bytes(pickle.dumps(_Payload(marker)))
        man = json.loads((run / gen / "manifest.json").read_text())
        man["optimizer.pt"] = hashlib.sha256(opt.read_bytes()).hexdigest()  # an attacker updates the manifest
        (run / gen / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(FlutterInputError, match="damaged"):
        load_checkpoint(run)
    assert not marker.exists()


@pytest.mark.parametrize("text", [
    "dict(x=().__class__.__base__.__subclasses__())",
    "__import__('os').system('echo pwned')",
    "dict(activation_fn=nn.Module)",
    "dict(**{'a': 1})",
])
def test_policy_kwargs_are_data_not_code(text):
    with pytest.raises(FlutterInputError):
        policy_kwargs_data(text)


def test_policy_kwargs_rl_zoo_form_and_mapping_agree():
    a = policy_kwargs_data("dict(net_arch=dict(pi=[64, 64], vf=[32]), log_std_init=-1.5, activation_fn=nn.ReLU)")
    b = policy_kwargs_data({"net_arch": {"pi": [64, 64], "vf": [32]}, "log_std_init": -1.5, "activation_fn": "ReLU"})
    assert a == b


def _copy_policy(tmp_path, name="ppo-partial"):
    dst = tmp_path / name
    shutil.copytree(ROOT / "agents" / "policies" / name, dst)
    return dst


def test_policy_folder_links_leaving_it_and_parent_config_are_not_read(tmp_path):
    folder = _copy_policy(tmp_path)
    outside = tmp_path / "secret.json"
    outside.write_text(json.dumps({"env_kwargs": {"observation": "full"}}))
    (folder / "config.json").unlink()
    (folder / "config.json").symlink_to(outside)
    with pytest.raises(FlutterInputError, match="outside .*: refused"):
        load_learned(folder)
    (folder / "config.json").unlink()
    (tmp_path / "config.json").write_text(json.dumps({"env_kwargs": {"observation": "full"}}))  # the parent's
    assert load_learned(folder).observation == "partial"  # never read: the default


@pytest.mark.parametrize("edit, needle", [
    ({"obs_dim": 3_000_000_000}, "obs_dim must be an integer in"),
    ({"obs_dim": 12.5}, "obs_dim must be an integer in"),
    ({"policy_kwargs": {"net_arch": [100_000, 100_000]}}, "declares a network of at least"),
    ({"policy_kwargs": {"net_arch": [-4]}}, "net_arch must list positive integer widths"),
])
def test_policy_json_sizes_are_checked_against_the_weights_first(tmp_path, edit, needle):
    # Reference: the weights file's own header; a 1 KB policy.json must not cost GiB (the peak
    # of Python's allocations while it is refused, bounded; a timing would fail under load)
    import tracemalloc

    folder = _copy_policy(tmp_path)
    spec = json.loads((folder / "policy.json").read_text())
    spec.update(edit)
    (folder / "policy.json").write_text(json.dumps(spec))
    tracemalloc.start()
    try:
        with pytest.raises(FlutterInputError, match=needle):
            load_learned(folder)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100e6, peak


def test_resume_refuses_a_linked_evaluation_log(tiny_run, tmp_path):
    root, _, _ = tiny_run
    run = tmp_path / "run"
    shutil.copytree(root / "full", run)
    target = tmp_path / "elsewhere.jsonl"
    target.write_text("")
    (run / "evaluations.jsonl").unlink()
    (run / "evaluations.jsonl").symlink_to(target)
    with pytest.raises(FlutterInputError, match="outside .*: refused"):
        train(resume=run, timesteps=4096, progress=False)
    assert target.read_text() == ""
    (run / "evaluations.jsonl").unlink()  # a hard link is the same file under two names: refused too
    os.link(target, run / "evaluations.jsonl")
    with pytest.raises(FlutterInputError, match="has 2 hard links .*: refused"):
        train(resume=run, timesteps=4096, progress=False)
    assert target.read_text() == ""


def test_shipped_policies_are_data_only():
    for name in ("ppo-partial", "ppo-full"):
        files = sorted(p.name for p in (ROOT / "agents" / "policies" / name).iterdir())
        assert files == ["config.json", "policy.json", "policy.safetensors"], files


# -- data loss --------------------------------------------------------------------------------------

def test_training_refuses_a_non_empty_folder_unless_forced(tiny_run, tmp_path):
    root, kw, _ = tiny_run
    out = tmp_path / "old"
    out.mkdir()
    (out / "evaluations.jsonl").write_text("{}\n")
    with pytest.raises(FlutterInputError, match="not empty.*--resume.*--force"):
        train(out=out, **kw)
    res = train(out=out, force=True, **{**kw, "timesteps": 1024})
    # the old run's evaluations are gone with it: the file holds this run's one, of its end
    rows = [json.loads(x) for x in (out / "evaluations.jsonl").read_text().splitlines()]
    assert res["timesteps"] == 1024 and [r["timesteps"] for r in rows] == [1024]


def test_best_score_is_strict_json(tiny_run):
    root, _, _ = tiny_run

    def bad(c):
        raise ValueError(c)

    json.loads((root / "full" / "best_score.json").read_text(), parse_constant=bad)


def test_resume_records_every_option_and_falls_back_past_a_damaged_generation(tiny_run, tmp_path):
    # Reference: the uninterrupted run; a resume from the previous generation (the newest
    # checkpoint truncated) must still end bit for bit on it, with the recorded options
    root, kw, full = tiny_run
    part = tmp_path / "part"
    train(out=part, _stop_at=2048, **kw)
    assert (part / "checkpoint.prev" / "manifest.json").is_file()
    cfg = json.loads((part / "config.json").read_text())
    assert cfg["checkpoint_every"] == 512 and cfg["eval"] == {"every": 1024, "episodes": 2, "duration_s": 0.4}
    assert cfg["checkpoint_seconds"] == 60.0 and isinstance(cfg["policy_kwargs"], dict)
    state = part / "checkpoint" / "state.npz"
    state.write_bytes(state.read_bytes()[:100])
    res = train(resume=part, progress=False)
    assert res["timesteps"] == 3072
    a, b = load_learned(root / "full" / "final"), load_learned(part / "final")
    for va, vb in zip(a.policy.state_dict().values(), b.policy.state_dict().values()):
        np.testing.assert_array_equal(va.numpy(), vb.numpy())
    evals = [json.loads(x)["timesteps"] for x in (part / "evaluations.jsonl").read_text().splitlines()]
    assert evals == [json.loads(x)["timesteps"] for x in (root / "full" / "evaluations.jsonl").read_text().splitlines()]


def test_resume_refuses_to_go_back_or_to_change_its_options(tiny_run, tmp_path, capsys):
    # Reference: the finished run's own step (3072) and recorded seed; refused, never reinterpreted
    from benchmarks.cli import main

    root, _, _ = tiny_run
    run = tmp_path / "run"
    shutil.copytree(root / "full", run)
    before = (run / "final" / "policy.safetensors").read_bytes()
    with pytest.raises(FlutterInputError, match=r"--timesteps 1024 is below the step 3072 "):
        train(resume=run, timesteps=1024, progress=False)
    for extra, needle in ((["--seed", "3"], "also given: --seed 3"), (["--env-kwarg", "mach=0.7"], "--env-kwarg")):
        assert main(["train", "--resume", str(run), *extra]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
    assert (run / "final" / "policy.safetensors").read_bytes() == before


def test_resume_without_checkpoint_says_so(tmp_path):
    (tmp_path / "config.json").write_text("{}")
    (tmp_path / "evaluations.jsonl").write_text('{"timesteps": 1024}\n')  # something was learned, nothing kept
    with pytest.raises(FlutterInputError, match="no checkpoint"):
        train(resume=tmp_path, progress=False)


def test_a_run_killed_before_its_first_checkpoint_resumes_from_the_start(tiny_run, tmp_path):
    # Reference: the uninterrupted run of the same options (the fixture's): a folder holding only
    # its config.json (a kill between it and the first checkpoint) resumes from step 0 to the
    # same final weights and the same evaluation rows
    root, kw, full = tiny_run
    run = tmp_path / "killed"
    run.mkdir()
    shutil.copy2(root / "full" / "config.json", run / "config.json")
    train(resume=run, progress=False)
    assert (run / "final" / "policy.safetensors").read_bytes() == (root / "full" / "final" /
                                                                   "policy.safetensors").read_bytes()

    def rows(p):
        return [{k: v for k, v in json.loads(line).items() if k != "wall_s"} for line in p.read_text().splitlines()]

    assert rows(run / "evaluations.jsonl") == rows(root / "full" / "evaluations.jsonl")


@pytest.mark.slow
def test_sigterm_checkpoints_and_exits_non_zero(tmp_path):
    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY.replace("n_timesteps: 3072", "n_timesteps: 2000000"))
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.cli", "train", "--config", str(cfg), "--out", str(out),
                             "--checkpoint-every", "1000000", "--checkpoint-seconds", "1", "--eval-every", "1000000",
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    deadline = time.time() + 120
    while time.time() < deadline and not (out / "checkpoint" / "manifest.json").exists():
        time.sleep(0.2)
    assert (out / "checkpoint" / "manifest.json").exists(), proc.stderr.read1().decode() if proc.poll() else ""
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()[-500:]
    assert b"SIGTERM" in err and b"--resume" in err
    snap, _ = load_checkpoint(out)
    assert snap["num_timesteps"] > 0


# -- the suite ---------------------------------------------------------------------------------------

def _tiny(**kw):
    base = dict(controllers=("open-loop", "lqr-partial"), machs=(0.9,), qbar_ratios=(1.5,), gust_intensities=(1.0,),
                episodes=2, duration=0.5, boundary_episodes=2, boundary_duration=0.5, boundary_step=0.25)
    base.update(kw)
    return Grid(**base)


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    run_suite(_tiny(), out, jobs=1, progress=False)
    return out


@pytest.mark.parametrize("damage", ["random", "empty_object", "list", "directory", "edited_value"])
def test_damaged_cells_are_moved_aside_and_recomputed(suite_run, tmp_path, damage):
    run = tmp_path / "run"
    shutil.copytree(suite_run, run)
    cell = next(p for p in sorted((run / "cells").glob("law_*.json")))
    if damage == "random":
        cell.write_bytes(os.urandom(200))
    elif damage == "empty_object":
        cell.write_text("{}")
    elif damage == "list":
        cell.write_text("[1, 2]")
    elif damage == "directory":
        cell.unlink()
        cell.mkdir()
    else:  # valid JSON, wrong value: the checksum catches it
        d = json.loads(cell.read_text())
        d["result"]["survival_rate"] = 0.123
        cell.write_text(json.dumps(d))
    run_suite(_tiny(), run, jobs=1, progress=False)
    assert (run / "results.json").read_text() == (suite_run / "results.json").read_text()
    assert any((run / "cells" / ".damaged").iterdir())


def test_cells_are_keyed_by_policy_content(tmp_path):
    from safetensors.torch import load_file, save_file

    pol = tmp_path / "pol"
    shutil.copytree(SHIPPED, pol)
    g = _tiny(controllers=(f"ppo:{pol}",))
    before = [t.id for t in tasks(g)]
    w = load_file(str(pol / "policy.safetensors"))
    w["action_net.weight"] = w["action_net.weight"] * 0.5
    save_file(w, str(pol / "policy.safetensors"))
    assert not set(before) & {t.id for t in tasks(g)}


def test_results_json_has_no_nan_tokens():
    from flutter_env.records.files import finite_or_null

    assert finite_or_null({"a": [1.0, float("nan"), float("inf")], "b": np.float64("nan")}) == {
        "a": [1.0, None, None], "b": None}


def test_garbage_policy_fails_before_any_cell(tmp_path):
    pol = tmp_path / "pol"
    shutil.copytree(SHIPPED, pol)
    (pol / "policy.safetensors").write_bytes(b"garbage")
    with pytest.raises(FlutterInputError, match="damaged"):
        run_suite(_tiny(controllers=("lqr-partial", f"ppo:{pol}")), tmp_path / "x", jobs=1, progress=False)
    assert not any((tmp_path / "x" / "cells").glob("*.json"))


def test_a_failing_task_keeps_every_other_cell(tmp_path, monkeypatch):
    real = TASK_KINDS["law"]

    def broken(t):
        if t.controller == "lqr-partial":
            raise RuntimeError("boom")
        return real(t)

    monkeypatch.setitem(TASK_KINDS, "law", broken)
    with pytest.raises(SuiteError, match="(?s)1 of 2 tasks failed.*law_lqr-partial.*boom"):
        run_suite(_tiny(), tmp_path, jobs=1, progress=False)
    assert len(list((tmp_path / "cells").glob("*.json"))) == 1
    assert not (tmp_path / "results.json").exists()


def _as_from_a_shell() -> None:
    """The child starts as a shell starts a command: SIGINT unblocked and at its default (a library
    loaded earlier in this test process may have blocked it in the mask a child inherits)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT, signal.SIGTERM])
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_ctrl_c_and_sigterm_stop_the_pool_and_kill_leaves_no_worker(tmp_path):
    argv = [sys.executable, "-m", "benchmarks.cli", "run", "--controllers", "lqr-partial,open-loop", "--machs", "0.9",
            "--qbar-ratios", "1,1.25,1.5,1.75,2", "--gust-intensities", "1", "--episodes", "4", "--duration", "30",
            "--jobs", "2", "--no-progress"]
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        out = tmp_path / sig.name
        proc = subprocess.Popen(argv + ["--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
                                preexec_fn=_as_from_a_shell)
        deadline = time.time() + 120
        workers: list[str] = []
        while time.time() < deadline and len(workers) < 2:
            time.sleep(0.3)
            workers = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
        time.sleep(1.0)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)  # a generous deadline: the outcome is checked, not a timing
        if sig != signal.SIGKILL:  # Ctrl-C and a scheduler's stop: what was kept, how to continue
            assert proc.returncode == (130 if sig == signal.SIGINT else 143), err.decode()[-800:]
            assert b"rerun the same command to resume" in err and b"Traceback" not in err
            assert (b"(SIGTERM)" in err) == (sig == signal.SIGTERM)
        time.sleep(2.0)
        alive = [w for w in workers if Path(f"/proc/{w}").exists()]
        assert not alive, (sig, alive)


# -- the cache ---------------------------------------------------------------------------------------

def test_cache_entry_that_is_a_directory_is_replaced_and_no_tmp_is_left(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))
    from flutter_env.records.cache import entry_key

    key = key_of("dir", 1)
    (tmp_path / f"t-{entry_key(key)[:32]}.npz").mkdir()
    calls = []
    cached_array("t", key, lambda: calls.append(1) or np.ones(3))
    cached_array("t", key, lambda: calls.append(1) or np.ones(3))
    assert len(calls) == 1 and not list(tmp_path.glob("*.tmp"))


def test_cache_write_failure_warns_and_leaves_no_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))

    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", full_disk)
    with pytest.warns(RuntimeWarning, match="cannot be written"):
        out = cached_array("t", key_of("full", 2), lambda: np.arange(3.0))
    assert np.array_equal(out, np.arange(3.0)) and not list(tmp_path.glob("*.tmp"))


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


def _die_once(item):
    """A task that kills its own worker the first time it runs (a marker file remembers)."""
    import os
    import signal as sig
    from pathlib import Path as P

    marker, value = item
    if marker and not P(marker).exists():
        P(marker).write_text("died")
        os.kill(os.getpid(), sig.SIGKILL)
    return value * 2


def test_a_killed_worker_is_rerun_not_a_hang(tmp_path):
    # Reference: the same tasks run serially; a worker SIGKILLed mid-task loses its task, which
    # the executor reruns in a rebuilt pool
    from benchmarks.running.executors import ProcessExecutor

    items = [(None, 1), (str(tmp_path / "m"), 2), (None, 3)]
    got = sorted((it[1], res, err) for it, res, err in ProcessExecutor(2).map(_die_once, items))
    assert got == [(1, 2, None), (2, 4, None), (3, 6, None)]
    assert (tmp_path / "m").exists()


@pytest.mark.parametrize("edit, needle", [
    (lambda c: c["eval"].update(every=0), "eval_every must be an integer >= 1, got 0"),
    (lambda c: c.update(seed="x"), "seed must be an integer"),
    (lambda c: c.pop("eval"), "recorded options .* are damaged"),
])
def test_resume_validates_the_recorded_options(tiny_run, tmp_path, edit, needle):
    # Reference: the same checks a new run's options get (TrainConfig); the manifest updated as
    # an editor of the folder would
    import hashlib

    root, _, _ = tiny_run
    run = tmp_path / "run"
    shutil.copytree(root / "full", run)
    for gen in ("checkpoint", "checkpoint.prev"):
        if not (run / gen).exists():
            continue
        p = run / gen / "config.json"
        cfg = json.loads(p.read_text())
        edit(cfg)
        p.write_text(json.dumps(cfg))
        man = json.loads((run / gen / "manifest.json").read_text())
        man["config.json"] = hashlib.sha256(p.read_bytes()).hexdigest()
        (run / gen / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(FlutterInputError, match=needle):
        train(resume=run, timesteps=4096, progress=False)
