FlutterSuppression-v0:
  batch_size: 512
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.9766992759668479
  gradient_steps: 4
  learning_rate: 0.0006466422717414558
  learning_starts: 10000
  n_envs: 8
  n_timesteps: 600000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.102524307349829
    net_arch:
    - 128
    - 128
  tau: 0.03529190911219516
  train_freq: 1
