FlutterSuppression-v0:
  batch_size: 32768
  clip_range: 0.24338165767646563
  ent_coef: 0.0
  gae_lambda: 0.9809533237646166
  gamma: 0.9872392994192561
  learning_rate: lin_0.0005458533399972028
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 1024
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.0857616516096775
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
