FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.29858940133366335
  ent_coef: 0.0
  gae_lambda: 0.9461995426870725
  gamma: 0.9592778742523919
  learning_rate: lin_0.0012740928494405477
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.214293980256192
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
