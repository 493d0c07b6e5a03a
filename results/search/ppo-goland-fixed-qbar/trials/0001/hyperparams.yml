FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.2756234872781891
  ent_coef: 0.0
  gae_lambda: 0.8278836192552516
  gamma: 0.9648142960589601
  learning_rate: 0.0002757390045709133
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 256
  n_timesteps: 2500000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.078839184214299
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
