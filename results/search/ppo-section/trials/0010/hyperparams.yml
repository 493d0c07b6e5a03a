FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2549566154437288
  ent_coef: 0.0
  gae_lambda: 0.9084659529895585
  gamma: 0.9594330594916376
  learning_rate: lin_0.001245641219009421
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.3493348953015687
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
