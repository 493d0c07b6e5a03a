FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.1966108910836352
  ent_coef: 0.0
  gae_lambda: 0.9098661612833135
  gamma: 0.9899757938338217
  learning_rate: lin_0.00040089795970980543
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.9531896116517233
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
