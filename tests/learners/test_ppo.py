"""PPO training, exact resume, learned-policy certificate (the PPO issue)."""

import json
from pathlib import Path

import numpy as np
import pytest
from training_helpers import TINY, assert_resume_exact, tiny_options  # tests/training_helpers.py

from agents.certificate import certify, finite_difference_jacobian, observation_jacobian
from agents.controllers.learned import load_learned
from agents.controllers.registry import is_learned, names, policy_path
from agents.learners.train import train
from benchmarks import BENCHMARKS_DIR, CHECKOUT, RESULTS_DIR
from flutter_env._validate import FlutterInputError

pytestmark = pytest.mark.slow  # trains, runs Ray or a subprocess suite (the slow lane)

SHIPPED = tuple(n for n in names() if is_learned(n))


def load_policy(name):
    return load_learned(policy_path(name), name)

@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("ppo")
    kw = tiny_options(root, seed=3, checkpoint_every=1024)
    full = train(out=root / "full", **kw)
    part = train(out=root / "part", _stop_at=2048, **kw)
    resumed = train(resume=root / "part", progress=False)
    return root, full, part, resumed


def test_short_run_checkpoints_and_writes_every_file(tiny_runs):
    root, full, part, _ = tiny_runs
    assert full["timesteps"] == 3072 and not full["interrupted"]
    assert part["interrupted"] and part["timesteps"] >= 2048
    # (file names of the data formats that replaced model.zip and state.pkl: no pickle on disk)
    for sub in ("checkpoint/policy.safetensors", "checkpoint/state.npz", "checkpoint/state.json",
                "checkpoint/optimizer.pt", "checkpoint/manifest.json", "best/policy.safetensors",
                "final/policy.safetensors", "final/policy.json", "config.json", "evaluations.jsonl"):
        assert (root / "full" / sub).is_file(), sub
    rows = [json.loads(line) for line in (root / "full" / "evaluations.jsonl").read_text().splitlines()]
    assert rows and {"survival_rate", "td_rms_delta_deg_per_mps"} <= set(rows[0])


def test_resume_matches_uninterrupted_run(tiny_runs):
    # Reference: the uninterrupted run with the same seed; the checkpoint holds the whole
    # training state at a rollout boundary, so the parameters agree bit for bit
    root, _, _, resumed = tiny_runs
    assert resumed["timesteps"] == 3072
    a = load_learned(root / "full" / "final")
    b = load_learned(root / "part" / "final")
    for (ka, va), (kb, vb) in zip(a.policy.state_dict().items(), b.policy.state_dict().items()):
        assert ka == kb
        np.testing.assert_array_equal(va.numpy(), vb.numpy())
    np.testing.assert_array_equal(a.obs_mean, b.obs_mean)
    # the evaluation an interruption at its checkpoint lost is redone on resume: the same rows
    # and the same best/ as uninterrupted (issue: results lost or silently changed)
    rows = [[{k: v for k, v in json.loads(x).items() if k != "wall_s"} for x in
             (root / run / "evaluations.jsonl").read_text().splitlines()] for run in ("full", "part")]
    assert rows[0] == rows[1]
    ba, bb = load_learned(root / "full" / "best"), load_learned(root / "part" / "best")
    for va, vb in zip(ba.policy.state_dict().values(), bb.policy.state_dict().values()):
        np.testing.assert_array_equal(va.numpy(), vb.numpy())


def test_a_finished_run_says_how_to_go_on_and_best_is_evaluated(tiny_runs, tmp_path):
    # Reference: the run's own records: best/ is the policy of an evaluation row, the final
    # step is evaluated, and the messages name what exists
    root, full, _, _ = tiny_runs
    rows = [json.loads(line) for line in (root / "full" / "evaluations.jsonl").read_text().splitlines()]
    assert rows[-1]["timesteps"] == full["timesteps"]
    best = json.loads((root / "full" / "best" / "config.json").read_text())
    assert best["evaluation"] in rows
    with pytest.raises(FlutterInputError, match=r"holds a finished run of 3072 steps.*--resume .* --timesteps N"):
        train(out=root / "full", obs="partial", seed=3, config=root / "tiny.yml", progress=False)
    again = train(resume=root / "full", progress=False)  # the checkpoint of the end: nothing left to do
    assert again["timesteps"] == 3072 and not again["interrupted"]


def test_reload_predicts_identically(tiny_runs):
    root, *_ = tiny_runs
    p1 = load_learned(root / "full" / "final")
    p2 = load_learned(root / "full")  # a run folder resolves to best/
    p3 = load_learned(root / "full" / "final")
    obs = np.random.default_rng(0).normal(size=(5, 12)).astype(np.float32) * 0.01
    np.testing.assert_array_equal(p1.predict(obs)[0], p3.predict(obs)[0])
    assert p2.predict(obs)[0].shape == (5, 1)


def test_jacobian_autograd_equals_finite_difference(tiny_runs):
    root, *_ = tiny_runs
    pol = load_learned(root / "full" / "final")
    o = np.zeros(12)
    J = observation_jacobian(pol, o)
    import torch

    def f(ob):
        with torch.no_grad():
            return float(pol.mean_action(torch.as_tensor(ob[None, :], dtype=torch.float64).float())[0, 0])

    step = np.sqrt(pol.obs_var + pol.epsilon) * 1e-2
    np.testing.assert_allclose(J, finite_difference_jacobian(f, o, step), rtol=2e-2, atol=1e-6 * np.abs(J).max())


def test_jacobian_of_exactly_linear_policy_is_its_gain():
    # Reference: for a = W o the effective gain is W, and the certificate's loop is Φ + Γ K
    import torch

    from agents.controllers.linear import design_law
    from flutter_env.envs.sb3 import flutter_vec_env

    venv = flutter_vec_env(1, seed=0, actuator="ideal", observation="partial")
    venv.reset()
    law = design_law("lqr-partial", venv.core.model(0.9))
    bound = law.bind(venv.observation_layout(), venv.position_limit)
    W = np.zeros(12)
    W[:10] = law.gains[0, 5:] / venv.position_limit

    class Linear:
        def mean_action(self, x):
            return x @ torch.as_tensor(W, dtype=torch.float32)[:, None]

    np.testing.assert_allclose(observation_jacobian(Linear(), np.zeros(12)), W, rtol=1e-6)
    c_lin, c_law = certify(Linear(), venv.core), certify(bound, venv.core)
    np.testing.assert_allclose(c_lin.gains_plant, law.gains[0], rtol=1e-5, atol=1e-12)
    assert c_lin.max_abs_eig == pytest.approx(c_law.max_abs_eig, rel=1e-6)
    z = design_law("lqr-partial", venv.core.model(0.9), dt=venv.core.dt)
    assert c_law.max_abs_eig == pytest.approx(np.abs(z.eigenvalues).max(), rel=1e-8)


def _promoted(name):
    import json

    return json.loads((policy_path(name) / "config.json").read_text()).get("promoted_from")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_policy_loads_and_survives_short_episode(name):
    # A policy trained at the design point survives it; a sweep family's median seed (promoted,
    # trained across the envelope) is the one the shipped study judged: reference, its row of
    # the first test-split condition in results/study/evaluations/
    from flutter_env.evaluation.runs import run_episodes

    pol = load_policy(name)
    info = _promoted(name)
    task_id = (pol.config.get("trained_on") or {}).get("task")
    if task_id is not None:
        # Reference: the task's recorded reference score of this policy
        # (results/tasks/tasks.json, the same records)
        from benchmarks.studies.task_scores import score

        res = json.loads((RESULTS_DIR / "tasks" / "tasks.json").read_text())
        want = next(t for t in res["tasks"] if t["id"] == task_id)["laws"][name]
        got = score(pol, task_id, pol.observation, want["episodes"], want["seed"])
        assert got["survived"] == want["survived"]
        assert got["mean_return"] == pytest.approx(want["mean_return"], rel=1e-6)
        return
    if info is None:
        res = run_episodes(pol, {"observation": pol.observation}, episodes=4, duration=5.0, seed=77)
        assert res["survival_rate"] == 1.0
        return
    from benchmarks.measure.split import evaluate_on_split, load_split

    own = CHECKOUT / info["sweep"] / "evaluations" / f"{info['run']}.json"  # the sweep it was promoted from
    study = RESULTS_DIR / "study" / "evaluations" / f"{info['run']}.json"
    if own.is_file() or not study.is_file():  # a family of a later study: its median seed's row on test split
        return _promoted_on_split_v4(name, own if own.is_file() else None)  # v4, first 100 records of the first
    recorded = json.loads(study.read_text())
    want = recorded["rows"][0]
    split = load_split()
    split = split.only(split.names[0])
    import torch

    from benchmarks.running.executors import _blas_single_thread

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as the study's evaluation tasks ran (a saturating law amplifies ulps)
    try:
        with _blas_single_thread():
            got = evaluate_on_split(pol, pol.observation, split, episodes=recorded["episodes"])["rows"][0]
    finally:
        torch.set_num_threads(threads)
    # survival and rms exactly; the share of steps at a limit to 0.01: a law that saturates and
    # diverges (sac-partial: 44 % of steps at a limit) amplifies last-bit differences of torch's
    # matrix products between runs (measured: 0.4336, 0.4386, 0.4413)
    renamed = {"rms_delta_deg_per_mps": "td_rms_delta_deg_per_mps",
               "rms_rate_deg_s_per_mps": "td_rms_delta_rate_deg_s_per_mps"}  # the study's older key names
    want = {renamed.get(k, k): v for k, v in want.items()}
    assert got["condition"] == want["condition"] and got["survival_rate"] == want["survival_rate"]
    # rms to 1e-5: the study ran on another machine, whose BLAS rounds the Mach 0.8 aerodynamic
    # tables differently in the last bits; a saturating law carries that to 5e-7 of the rms
    # (measured: 4.8442406 here, with the engine and with the per-cell loop alike, 4.8442429 there)
    for k in ("td_rms_delta_deg_per_mps", "td_rms_delta_rate_deg_s_per_mps"):
        assert (got[k] is None) == (want[k] is None) and (want[k] is None or got[k] == pytest.approx(want[k], rel=1e-5))
    assert got["limit_fraction"] == pytest.approx(want["limit_fraction"], abs=0.01)


def test_evaluate_learned_policy_keys(capsys):
    from benchmarks.cli import main

    assert main(["evaluate", "--controller", "ppo-partial-design", "--episodes", "2", "--duration", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("closed_loop_max_abs_eig", "closed_loop_max_real", "flutter_mode_damping", "effective_gains_plant",
                "lqr-partial_gains", "lin_rms_delta_deg_per_mps", "survival_rate", "td_rms_delta_deg_per_mps"):
        assert key in out
    assert out["closed_loop_max_abs_eig"] < 1 and out["closed_loop_max_real"] < 0
    assert len(out["effective_gains_plant"]) == 15
    assert main(["evaluate", "--controller", "ppo:/no/such/run", "--json"]) == 2
    assert "policy file not found" in capsys.readouterr().err


def test_resume_with_state_dependent_exploration_is_exact(tmp_path):
    # Reference: the uninterrupted run.  gSDE (a search point's use_sde) draws its exploration
    # matrix at each rollout's start from torch's generator, which the checkpoint holds
    cfg = tmp_path / "sde.yml"
    cfg.write_text(TINY + "  use_sde: true\n")
    assert_resume_exact(tmp_path, 2048, obs="partial", seed=4, config=cfg)


def _promoted_on_split_v4(name: str, recorded_path: Path | None = None) -> None:
    """Reference: the shipped verdict's evaluation of ``name`` on test split v4
    (results/verdict-shipped-v4/evaluations/NAME.json), or the evaluation of its run in
    the sweep it was promoted from (``recorded_path``): its first condition's first 100 records
    survive and fail alike, with the same rms δ, when the law is made by its name (per Mach)."""
    from benchmarks.measure.split import evaluate_on_split, load_split

    recorded_path = recorded_path or RESULTS_DIR / "verdict-shipped-v4" / "evaluations" / f"{name}.json"
    recorded = json.loads(recorded_path.read_text())
    split = load_split(BENCHMARKS_DIR / "test_split_v4.json")
    split = split.only(split.names[0])
    law = load_policy(name)
    got = evaluate_on_split(name, law.observation, split, episodes=100)["rows"][0]["episode_data"]
    want = recorded["rows"][0]["episode_data"]
    assert got["seed"] == want["seed"] and got["survived"] == want["survived"][:100]
    np.testing.assert_allclose([np.nan if v is None else v for v in got["rms_delta_deg_per_mps"]],
                               [np.nan if v is None else v for v in want["rms_delta_deg_per_mps"][:100]], rtol=1e-6)


def test_a_training_runs_torch_and_the_blas_on_one_thread_whatever_the_caller_set(tmp_path):
    # Reference: a sweep worker's threading (agents.learners.threads.single_threaded): a
    # standalone `train` whose BLAS ran on the machine's cores trained other weights from the
    # same seed and options than the sweep's worker (ppo-partial-robust's run against the robust
    # sweep's seed 0: their first evaluations' returns 66.8 and 72.7).  Checked on the thread
    # pools loaded before the run (those a caller's limit reaches too)
    import torch
    from threadpoolctl import threadpool_info, threadpool_limits

    cfg = tmp_path / "tiny.yml"
    cfg.write_text(TINY)
    seen = []

    def pools() -> dict:
        return {i["filepath"]: i["num_threads"] for i in threadpool_info()}

    torch_before = torch.get_num_threads()
    with threadpool_limits(limits=2):
        caller = pools()
        train(out=tmp_path / "run", obs="partial", seed=0, config=cfg, eval_every=1024, eval_episodes=2,
              eval_duration=0.4, checkpoint_every=1024, progress=False,
              on_checkpoint=lambda step: seen.append((torch.get_num_threads(), pools())))
        after = pools()
    assert seen and all(t == 1 and all(p[f] == 1 for f in caller) for t, p in seen)
    assert torch.get_num_threads() == torch_before and all(after[f] == n for f, n in caller.items())
