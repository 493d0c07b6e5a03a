"""The learner tests' shared pieces (tests/ is on the path: pytest puts the root conftest's
folder there): a tiny PPO entry and the exact-resume check."""

import numpy as np

from agents.controllers.learned import load_learned
from agents.learners.train import train

# constant learning rate: with rl-zoo's linear decay the last update has rate 0 and could not
# show a resume that went wrong
TINY = """
FlutterSuppression-v0:
  n_envs: 4
  n_timesteps: 3072
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 256
  n_epochs: 2
  gamma: 0.99
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[16, 16], log_std_init=-1.5)"
"""


def tiny_options(root, seed: int, checkpoint_every: int) -> dict:
    """``train`` options of a tiny partial-state run: :data:`TINY` written to root/tiny.yml, short
    periodic evaluations (the learner tests' module fixtures)."""
    cfg = root / "tiny.yml"
    cfg.write_text(TINY)
    return dict(obs="partial", seed=seed, config=cfg, eval_every=1024, eval_episodes=2, eval_duration=0.4,
                checkpoint_every=checkpoint_every, progress=False)


def assert_resume_exact(root, stop_at: int, **kw) -> None:
    """Train ``kw`` uninterrupted into root/full and interrupted at ``stop_at`` then resumed into
    root/part; the final weights agree bit for bit (the tests' reference for an exact resume)."""
    kw = dict(eval_every=1024, eval_episodes=2, eval_duration=0.4, checkpoint_every=1024, progress=False, **kw)
    train(out=root / "full", **kw)
    train(out=root / "part", _stop_at=stop_at, **kw)
    train(resume=root / "part", progress=False)
    a, b = load_learned(root / "full" / "final"), load_learned(root / "part" / "final")
    for va, vb in zip(a.policy.state_dict().values(), b.policy.state_dict().values()):
        np.testing.assert_array_equal(va.numpy(), vb.numpy())
