FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.25541187613581573
  ent_coef: 0.0
  gae_lambda: 0.930459908882849
  gamma: 0.9790884433528584
  learning_rate: lin_0.0007202434772499769
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.61590833695792
    net_arch:
    - 32
    - 32
  use_sde: false
  vf_coef: 0.5
