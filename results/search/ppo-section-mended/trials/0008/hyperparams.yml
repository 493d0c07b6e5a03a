FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.29115129181852206
  ent_coef: 0.0
  gae_lambda: 0.8011390790588826
  gamma: 0.9772566437739926
  learning_rate: lin_0.00024414649798156906
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 5
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.3384676251217043
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
