FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.20028658273453362
  ent_coef: 0.0
  gae_lambda: 0.9232548941312053
  gamma: 0.9917327582509836
  learning_rate: lin_0.00029284878842097457
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.8885692548578112
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
