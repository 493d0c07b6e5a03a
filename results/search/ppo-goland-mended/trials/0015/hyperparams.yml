FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.16005117694449722
  ent_coef: 0.0
  gae_lambda: 0.9712813906721259
  gamma: 0.9976163182953901
  learning_rate: lin_0.00019419570880812743
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.8253589038336373
    net_arch:
    - 128
    - 128
  use_sde: false
  vf_coef: 0.5
