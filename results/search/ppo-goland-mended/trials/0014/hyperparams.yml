FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.21034760075837589
  ent_coef: 0.0
  gae_lambda: 0.8037357428831566
  gamma: 0.9903195920454477
  learning_rate: lin_0.0009705026868133197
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
    log_std_init: -1.3428524612583144
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
