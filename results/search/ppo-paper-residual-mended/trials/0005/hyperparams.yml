FlutterSuppression-v0:
  batch_size: 16384
  clip_range: 0.22942526338858202
  ent_coef: 0.0
  gae_lambda: 0.9023774334306865
  gamma: 0.9526699967130157
  learning_rate: lin_6.867938976515282e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.7448151846727686
    net_arch:
    - 256
    - 256
  use_sde: true
  vf_coef: 0.5
