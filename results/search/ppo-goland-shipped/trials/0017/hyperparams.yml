FlutterSuppression-v0:
  batch_size: 512
  clip_range: 0.21910336901960878
  ent_coef: 0.0
  gae_lambda: 0.9814417717257274
  gamma: 0.9942559269812612
  learning_rate: 0.0004939487670284408
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 64
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.866175020819261
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
