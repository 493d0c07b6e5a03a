FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.27347002112775776
  ent_coef: 0.0
  gae_lambda: 0.9424587346712934
  gamma: 0.9709393594825465
  learning_rate: lin_0.0001484961615278691
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 256
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.1459307454220844
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
