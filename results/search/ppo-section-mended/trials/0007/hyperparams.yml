FlutterSuppression-v0:
  batch_size: 1024
  clip_range: 0.1283007159497106
  ent_coef: 0.0
  gae_lambda: 0.8105335949310686
  gamma: 0.9831473983783992
  learning_rate: lin_6.708157729726292e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.4812311858618357
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
