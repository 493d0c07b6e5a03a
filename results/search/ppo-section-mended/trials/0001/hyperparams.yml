FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.23409350203568044
  ent_coef: 0.0
  gae_lambda: 0.8278836192552516
  gamma: 0.9648142960589601
  learning_rate: 0.0002757390045709133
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
    log_std_init: -1.09776629397339
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
