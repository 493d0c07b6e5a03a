FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.12950306186577812
  ent_coef: 0.0
  gae_lambda: 0.9345259793547244
  gamma: 0.981257777831139
  learning_rate: 0.002919098481184047
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 512
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.166013079004559
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
