FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.26076454577576197
  ent_coef: 0.0
  gae_lambda: 0.8734130172644782
  gamma: 0.9912073728372613
  learning_rate: 0.0009507831005498684
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.0717635296588297
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
