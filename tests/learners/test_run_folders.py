"""Training run folders: crafted checkpoints run no code, no work is lost, resume refuses what it cannot continue
(the robustness issue).

Each test names the failure it pins; each failed on the code before the fix."""

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hostile import Payload
from training_helpers import TINY, tiny_options  # tests/training_helpers.py

import flutter_env  # noqa: F401
from agents.controllers.learned import load_learned
from agents.learners.checkpoint import load_checkpoint
from agents.learners.train import train
from benchmarks.cli import main
from flutter_env._validate import FlutterInputError

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("robust")
    kw = tiny_options(root, seed=5, checkpoint_every=512)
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
        opt.write_bytes(pickle.dumps(Payload(marker)))
        man = json.loads((run / gen / "manifest.json").read_text())
        man["optimizer.pt"] = hashlib.sha256(opt.read_bytes()).hexdigest()  # an attacker updates the manifest
        (run / gen / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(FlutterInputError, match="damaged"):
        load_checkpoint(run)
    assert not marker.exists()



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


def test_a_tasks_seed_runs_promote_their_validation_median_without_a_sweep(tiny_run, tmp_path):
    # Reference: benchmarks.studies.seeds.median_seeds over the runs named FAMILY-seedK (the
    # lower median of the validation scores), as a sweep's promotion picks it
    from benchmarks.studies.seeds import median_seeds, promote

    root, _, _ = tiny_run
    for k in range(3):
        shutil.copytree(root / "full", tmp_path / "runs" / f"ppo-task-seed{k}")
    shutil.copytree(root / "full", tmp_path / "runs" / "other-seed0")
    got = promote(tmp_path, "ppo-task", tmp_path / "policy")
    want = median_seeds(tmp_path, {"ppo-task": [f"ppo-task-seed{k}" for k in range(3)]})["ppo-task"]
    assert got["run"] == want["run"] and got["ranking_by_validation"] == want["ranking_by_validation"]
    assert load_learned(tmp_path / "policy").observation == "partial"
    with pytest.raises(FlutterInputError, match="no finished runs/nope-seed"):
        promote(tmp_path, "nope", tmp_path / "p2")
    # the ranking recorded beside the runs; the task recorded only where the runs flew its condition
    assert json.loads((tmp_path / "median_seed.json").read_text())["ppo-task"]["run"] == want["run"]
    promote(tmp_path, "ppo-task", tmp_path / "p3", task_id="FlutterPaperWing-v0")
    on = json.loads((tmp_path / "p3" / "config.json").read_text())["trained_on"]
    run_cfg = json.loads((tmp_path / "runs" / want["run"] / "config.json").read_text())
    assert on["task"] == "FlutterPaperWing-v0" and on["command"] == run_cfg["command"]
    with pytest.raises(FlutterInputError, match="--task FlutterSection-v0: .* was trained with wing=None, "
                                                "the task sets wing='typical-section-flap'"):
        promote(tmp_path, "ppo-task", tmp_path / "p4", task_id="FlutterSection-v0")
    assert not (tmp_path / "p4").exists()
