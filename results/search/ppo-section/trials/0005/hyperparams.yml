FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.15454286741854126
  ent_coef: 0.0
  gae_lambda: 0.812283055759493
  gamma: 0.9598099561565688
  learning_rate: lin_0.00012644875632968872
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
    log_std_init: -2.43291339332628
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
