FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.29668013543506255
  ent_coef: 0.0
  gae_lambda: 0.9325684766734814
  gamma: 0.9850259836900439
  learning_rate: lin_0.002621170802969579
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 128
  n_timesteps: 2000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.367519826205501
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
