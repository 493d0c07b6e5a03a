FlutterSuppression-v0:
  batch_size: 16384
  clip_range: 0.13256773396159227
  ent_coef: 0.0
  gae_lambda: 0.9563378326597769
  gamma: 0.9724746041132513
  learning_rate: lin_0.0013843426014601957
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 7
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.60640646075875
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
