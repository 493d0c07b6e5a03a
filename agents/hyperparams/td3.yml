# TD3 hyperparameters for FlutterSuppression-v0, in rl-baselines3-zoo's format:
#
#   flutter-bench train --algo td3 --obs partial --seed 0 --out runs/td3-partial
#
# Why these values (sac.yml explains the shared ones):
# - noise_type normal, noise_std 0.2 (of the position limit): TD3's policy is deterministic;
#   Gaussian action noise of about 0.2 explores the range a stabilising law uses without
#   banging the surface from stop to stop.
# - net_arch [64, 64] for actor and critics; policy_delay 2, target noise as TD3's defaults.
FlutterSuppression-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_rate: !!float 1e-3
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  noise_type: 'normal'
  noise_std: 0.2
  policy_kwargs: "dict(net_arch=[64, 64])"
