FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2864484477723105
  ent_coef: 0.0
  gae_lambda: 0.8731925471501418
  gamma: 0.954196943048302
  learning_rate: lin_0.0008134184615213553
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.9814671313228522
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
