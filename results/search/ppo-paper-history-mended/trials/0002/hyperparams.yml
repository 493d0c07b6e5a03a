FlutterSuppression-v0:
  batch_size: 16384
  clip_range: 0.2570670295633347
  ent_coef: 0.0
  gae_lambda: 0.8798698823966229
  gamma: 0.9713307972382955
  learning_rate: lin_0.00029801277722190885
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
    log_std_init: -1.9842617296348881
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
