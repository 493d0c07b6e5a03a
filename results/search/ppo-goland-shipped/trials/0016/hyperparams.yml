FlutterSuppression-v0:
  batch_size: 1024
  clip_range: 0.24335826891582
  ent_coef: 0.0
  gae_lambda: 0.9758408793584723
  gamma: 0.9919493278456346
  learning_rate: 7.944746900735779e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 7
  n_steps: 64
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0793430148759477
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
