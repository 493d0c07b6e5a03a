FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: lin_0.0003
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
    log_std_init: -1.5
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
