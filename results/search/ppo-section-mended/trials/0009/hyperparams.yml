FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.19146189535862154
  ent_coef: 0.0
  gae_lambda: 0.9341897331699843
  gamma: 0.9691769453897268
  learning_rate: lin_0.001734978231602778
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0282281462042047
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
