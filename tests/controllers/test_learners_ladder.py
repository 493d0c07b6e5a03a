"""Off-policy learners (SAC, TD3): training, exact resume with the replay buffer, loading as a
law with a stability certificate.

Reference: an uninterrupted run of the same seed (bit for bit: every weight equal).
"""

import pytest
import yaml

from agents.learners.algorithms import ALGORITHMS
from agents.learners.train import train

pytestmark = pytest.mark.slow  # trains, runs Ray or a subprocess suite (the slow lane)


def _small_yaml(algo, tmp_path):
    hp = yaml.safe_load(ALGORITHMS[algo].hyperparams.read_text())
    entry = hp["FlutterSuppression-v0"]
    entry.update({"learning_starts": 200, "buffer_size": 4000, "batch_size": 64})
    p = tmp_path / f"{algo}.yml"
    p.write_text(yaml.safe_dump(hp))
    return p


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_offpolicy_resume_is_exact(algo, tmp_path):
    from safetensors.torch import load_file

    cfg = _small_yaml(algo, tmp_path)
    kw = dict(algo=algo, obs="partial", timesteps=1600, seed=3, n_envs=4, config=cfg, eval_every=10**9,
              progress=False, checkpoint_every=800)
    train(out=tmp_path / "a", **kw)
    train(out=tmp_path / "b", _stop_at=800, **kw)
    summary = train(resume=tmp_path / "b", progress=False)
    assert summary["timesteps"] == 1600 and not summary["interrupted"]
    a = load_file(str(tmp_path / "a" / "final" / "policy.safetensors"))
    b = load_file(str(tmp_path / "b" / "final" / "policy.safetensors"))
    assert set(a) == set(b)
    for k in a:
        assert (a[k] == b[k]).all(), k


def test_offpolicy_policy_loads_as_a_law_with_a_certificate(tmp_path):
    from agents.certificate import certify
    from agents.controllers.learned import load_learned
    from flutter_env.envs.sb3 import flutter_vec_env
    from flutter_env.evaluation.runs import run_episodes

    cfg = _small_yaml("sac", tmp_path)
    train(algo="sac", obs="partial", timesteps=600, seed=0, n_envs=2, config=cfg, out=tmp_path / "r",
          eval_every=10**9, progress=False)
    law = load_learned(tmp_path / "r")
    r = run_episodes(law, {"observation": "partial"}, 2, 0.5, 0)
    assert 0.0 <= r["survival_rate"] <= 1.0
    v = flutter_vec_env(1, seed=0)
    v.reset()
    cert = certify(law, v.core)
    assert cert.max_abs_eig > 0 and cert.controller.D.shape == (1, v.core.obs_dim)


def test_recurrent_ppo_resume_exact_and_linearised_with_its_memory(tmp_path):
    # Reference: an uninterrupted run (bit for bit), and for the linearisation the policy's
    # own response: a small observation step moves the action as D_c predicts
    import numpy as np
    import torch
    from safetensors.torch import load_file

    from agents.certificate import certify
    from agents.controllers.learned import load_learned
    from flutter_env.envs.sb3 import flutter_vec_env

    hp = yaml.safe_load(ALGORITHMS["recurrent-ppo"].hyperparams.read_text())
    hp["FlutterSuppression-v0"].update({"n_steps": 64, "batch_size": 64, "n_epochs": 2})
    cfg = tmp_path / "rppo.yml"
    cfg.write_text(yaml.safe_dump(hp))
    kw = dict(algo="recurrent-ppo", obs="sensors", timesteps=512, seed=2, n_envs=4, config=cfg, eval_every=10**9,
              progress=False, checkpoint_every=256)
    train(out=tmp_path / "a", **kw)
    train(out=tmp_path / "b", _stop_at=256, **kw)
    train(resume=tmp_path / "b", progress=False)
    a = load_file(str(tmp_path / "a" / "final" / "policy.safetensors"))
    b = load_file(str(tmp_path / "b" / "final" / "policy.safetensors"))
    for k in a:
        assert (a[k] == b[k]).all(), k
    law = load_learned(tmp_path / "a")
    assert law.recurrent
    v = flutter_vec_env(1, seed=0, observation="sensors")
    v.reset()
    cert = certify(law, v.core)
    lin = cert.controller
    n = lin.A.shape[0]
    assert n == 2 * law.policy.lstm_actor.hidden_size and lin.D.shape == (1, v.core.obs_dim)
    # D_c against a finite difference of the LSTM step at the trim memory
    o0 = torch.zeros(1, v.core.obs_dim)
    lstm = law.policy.lstm_actor
    h = torch.zeros(lstm.num_layers, 1, lstm.hidden_size)
    c = torch.zeros_like(h)
    with torch.no_grad():
        for _ in range(5000):
            _, h, c = law._lstm_step(o0, h, c)
        e = torch.zeros_like(o0)
        e[0, 0] = 1e-3
        ap, _, _ = law._lstm_step(o0 + e, h, c)
        am, _, _ = law._lstm_step(o0 - e, h, c)
    fd = float((ap - am)[0, 0]) / 2e-3
    assert fd == pytest.approx(lin.D[0, 0], rel=1e-3, abs=1e-6)
    assert np.isfinite(cert.max_abs_eig)
