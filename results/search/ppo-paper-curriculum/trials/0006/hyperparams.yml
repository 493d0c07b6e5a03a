FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.14713064034063883
  ent_coef: 0.0
  gae_lambda: 0.8646464231063865
  gamma: 0.9534773170439608
  learning_rate: 0.00015231851938145148
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 512
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.6593081526799563
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
