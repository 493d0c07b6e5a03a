FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.1767472762187906
  ent_coef: 0.0
  gae_lambda: 0.8777791988074763
  gamma: 0.9888707725153976
  learning_rate: lin_0.00011956055330514436
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 1024
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.458440356334061
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
