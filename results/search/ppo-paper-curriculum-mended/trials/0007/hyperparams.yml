FlutterSuppression-v0:
  batch_size: 1024
  clip_range: 0.12003092412292668
  ent_coef: 0.0
  gae_lambda: 0.8138216017017622
  gamma: 0.9875209370903847
  learning_rate: lin_0.00029456346612569074
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.2843559798168016
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
