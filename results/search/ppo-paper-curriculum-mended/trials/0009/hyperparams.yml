FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.25159964866548823
  ent_coef: 0.0
  gae_lambda: 0.870206721019364
  gamma: 0.9548148914524358
  learning_rate: lin_0.00029582154149257527
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 64
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.7505529421945378
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
