FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.18204496700414582
  ent_coef: 0.0
  gae_lambda: 0.9634292891314957
  gamma: 0.9794078459736637
  learning_rate: lin_0.0007789146420281434
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0145757607709713
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
