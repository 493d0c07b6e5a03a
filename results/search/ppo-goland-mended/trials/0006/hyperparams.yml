FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.20825839257854747
  ent_coef: 0.0
  gae_lambda: 0.9371525166441959
  gamma: 0.9670250257779912
  learning_rate: lin_0.002247749188715067
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.40006379945633
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
