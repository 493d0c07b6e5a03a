FlutterSuppression-v0:
  batch_size: 16384
  clip_range: 0.28732480340068206
  ent_coef: 0.0
  gae_lambda: 0.8259586928063808
  gamma: 0.9837182182133923
  learning_rate: lin_0.00048011399864855144
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.805511600406423
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
