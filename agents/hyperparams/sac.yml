# SAC hyperparameters for FlutterSuppression-v0, in rl-baselines3-zoo's format:
#
#   flutter-bench train --algo sac --obs partial --seed 0 --out runs/sac-partial
#
# Why these values:
# - log_std_init -1.5 and net_arch [64, 64], as PPO's (ppo.yml): the initial action noise
#   explores around what a stabilising law commands (about half the position limit rms).
# - learning_starts 10 000 (20 s of one copy's flight, 2.5 s each of 8 copies): the replay
#   buffer holds diverged and surviving episodes before the first update.
# - buffer_size 300 000 (75 s of simulated flight a copy with 8 copies): enough to span
#   many gust records, small enough for checkpoints of a few tens of MB (the buffer is part
#   of the exact-resume checkpoint).
# - gamma 0.99 as PPO's: a horizon of about 100 steps (0.2 s), longer than the flutter
#   mode's e-folding time at 1.5 × q̄_F (38 steps).
# - train_freq 1, gradient_steps 1 with 8 copies: one gradient step per 8 environment steps,
#   the cost of SAC's updates being what limits its speed.
# - normalize observations only (VecNormalize): the reward is already of order 1 a step.
FlutterSuppression-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
