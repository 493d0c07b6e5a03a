# PPO hyperparameters for FlutterSuppression-v0 with observation="full" (the shipped
# ppo-full), in rl-baselines3-zoo's format.  Identical to ppo.yml but for gamma = 0.995:
# with the full state the agent also feeds back the modal displacements, whose gust-driven
# excursions saturate the surface in strong gusts; the longer horizon (about 200 steps,
# 0.4 s) lets it weigh that against divergence.  Of three full-state runs (gamma 0.99 at
# 1 m/s, gamma 0.99 at 1.4 m/s, gamma 0.995 at 1 m/s) this one survived 100 % on separate
# selection seeds (README): as well as the 1.4 m/s run, with lower rms δ and δ̇.
#
# The partial-state agent's file, ppo.yml, explains the other choices:
#
#   python -m rl_zoo3.train --algo ppo --env FlutterSuppression-v0 --gym-packages flutter_env \
#       --conf-file agents/hyperparams/ppo.yml
#
# trains with them (rl-zoo steps a DummyVecEnv of single environments; `flutter-bench train`
# reads the same entry and steps the batched twin, measured by `python -m benchmarks.timing.speed_train`).  Add
# `--env-kwargs observation:"'full'"` for the full-state agent.
#
# Why these values:
# - log_std_init -1.5 (initial action noise std 0.22 of the position limit): a working law uses
#   about 0.47 of the position limit rms at 1 m/s of gust (the partial-state LQR law on
#   newsom: 5.6 deg of the paper's 12 deg), so the noise explores around what a stabilising law commands
#   instead of banging the surface from stop to stop, which is what PPO's default std of 1
#   (log_std 0) does; a too-wide initial noise was found to halve the performance of learned
#   flutter laws in earlier learned-vs-LQR flutter studies.
# - normalize: the observations span 1e-4 (q̇) to 1e3 (q̈, 1/s²); VecNormalize puts them on
#   one scale (statistics saved with the model and frozen at evaluation).
# - linear learning-rate decay: late updates refine the nearly linear law instead of
#   shaking it.
# - n_envs 64 x n_steps 128 = 8192 samples an update, 2 minibatches of 4096, 5 epochs: PPO's
#   update is most of its time, and large minibatches make it cheap on a CPU (one thread:
#   16 x 256, batch 512, 10 epochs ran at 12.7 k steps/s, these at 53 k).  The rollout of 128
#   steps (0.26 s) is longer than the flutter mode's e-folding time, so GAE still sees
#   divergence.  Not worse for it: 6 M steps of ppo-partial at Mach 0.9 with these settings
#   survive 16 of 20 60-s episodes (the earlier settings' shipped policy: 11 of 20), and a
#   learning rate of lin_1e-3 gave the same 16 of 20 (`flutter-bench evaluate
#   --controller ppo:RUN/best --episodes 20 --duration 60`).
FlutterSuppression-v0:
  n_envs: 64
  n_timesteps: !!float 6e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 128
  batch_size: 4096
  n_epochs: 5
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
