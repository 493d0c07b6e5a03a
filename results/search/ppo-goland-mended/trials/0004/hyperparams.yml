FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.28573066833931554
  ent_coef: 0.0
  gae_lambda: 0.8551563656528374
  gamma: 0.9665799550884615
  learning_rate: lin_0.0005019928596787789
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
    log_std_init: -2.0806928971856085
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
