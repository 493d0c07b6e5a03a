FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.16090312028466897
  ent_coef: 0.0
  gae_lambda: 0.8636955357776892
  gamma: 0.9888944693936447
  learning_rate: lin_0.0016985181021308487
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
    log_std_init: -0.8591447615114892
    net_arch:
    - 32
    - 32
  use_sde: false
  vf_coef: 0.5
