FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2156696828202255
  ent_coef: 0.0
  gae_lambda: 0.9671944517300547
  gamma: 0.9925919883625149
  learning_rate: lin_0.0009750186478939577
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.7512702738082497
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
