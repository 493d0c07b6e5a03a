FlutterSuppression-v0:
  batch_size: 1024
  clip_range: 0.21817256348327016
  ent_coef: 0.0
  gae_lambda: 0.9696599213260544
  gamma: 0.9750305526546854
  learning_rate: 0.00047683923603994
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 64
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.6494247546860437
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
