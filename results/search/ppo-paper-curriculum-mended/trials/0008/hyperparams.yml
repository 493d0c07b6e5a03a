FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.1679381304396045
  ent_coef: 0.0
  gae_lambda: 0.8774628448200215
  gamma: 0.9894620101714171
  learning_rate: lin_0.0008463409897530945
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.6027049054520757
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
