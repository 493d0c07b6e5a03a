FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.17348294404183268
  ent_coef: 0.0
  gae_lambda: 0.8833421167230957
  gamma: 0.9971374359581693
  learning_rate: 9.265851816232549e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 256
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.3742255783371409
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
