FlutterSuppression-v0:
  batch_size: 1024
  buffer_size: 300000
  gamma: 0.9648142960589601
  gradient_steps: 4
  learning_rate: 0.0004130399570052625
  learning_starts: 10000
  n_envs: 8
  n_timesteps: 600000.0
  noise_std: 0.2911132412014313
  noise_type: normal
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 128
    - 128
  tau: 0.006082794735816527
  train_freq: 4
