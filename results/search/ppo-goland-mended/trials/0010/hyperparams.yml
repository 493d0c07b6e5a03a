FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.21774646358641547
  ent_coef: 0.0
  gae_lambda: 0.9330029978974426
  gamma: 0.9654252710898256
  learning_rate: lin_0.00011134346078159237
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 5
  n_steps: 1024
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.9092324441704417
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
