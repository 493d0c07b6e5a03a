FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.21447755008164787
  ent_coef: 0.0
  gae_lambda: 0.9508925155802096
  gamma: 0.9895977354070266
  learning_rate: lin_0.00042552105665062716
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 7
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.8943764530508698
    net_arch:
    - 32
    - 32
  use_sde: false
  vf_coef: 0.5
