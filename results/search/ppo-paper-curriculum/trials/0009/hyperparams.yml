FlutterSuppression-v0:
  batch_size: 32768
  clip_range: 0.1731842233562419
  ent_coef: 0.0
  gae_lambda: 0.9700719496717748
  gamma: 0.9603343329453369
  learning_rate: 0.00026179957433693836
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 512
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.9549752548923646
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
