FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.18735950871232238
  ent_coef: 0.0
  gae_lambda: 0.9067358188147411
  gamma: 0.9975213397144135
  learning_rate: 0.000379799046381547
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.077185266979355
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
