FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2549566154437288
  ent_coef: 0.0
  gae_lambda: 0.9492113584727162
  gamma: 0.952460863376741
  learning_rate: lin_7.303740762936098e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 7
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.6184178713362292
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
