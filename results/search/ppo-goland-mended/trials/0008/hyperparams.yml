FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.251956261499749
  ent_coef: 0.0
  gae_lambda: 0.9785272476809803
  gamma: 0.9886580483233053
  learning_rate: lin_0.00010518238529452096
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.30060583836723
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
