FlutterSuppression-v0:
  batch_size: 512
  clip_range: 0.1867234439347973
  ent_coef: 0.0
  gae_lambda: 0.9564211818438606
  gamma: 0.9778431013754998
  learning_rate: lin_0.0003258103382992138
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 64
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.3706872835192208
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
