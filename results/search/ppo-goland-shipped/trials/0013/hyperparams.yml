FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.2026021697442592
  ent_coef: 0.0
  gae_lambda: 0.9631364503820596
  gamma: 0.9742936847730295
  learning_rate: 0.000973134891052209
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 64
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.455357161615738
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
