FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.2026215250869848
  ent_coef: 0.0
  gae_lambda: 0.8898843380923989
  gamma: 0.9799392770686582
  learning_rate: lin_0.0007135246557960042
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 256
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.6313710812900859
    net_arch:
    - 32
    - 32
  use_sde: false
  vf_coef: 0.5
