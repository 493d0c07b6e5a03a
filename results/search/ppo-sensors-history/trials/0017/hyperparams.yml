FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.23895366728108958
  ent_coef: 0.0
  gae_lambda: 0.8966809039440776
  gamma: 0.9504505738554239
  learning_rate: 0.00013644814929678571
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 1024
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.7211427773253938
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
