FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.2873511534287131
  ent_coef: 0.0
  gae_lambda: 0.8098194759589825
  gamma: 0.9706403560365333
  learning_rate: 0.00012531945798439098
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 5
  n_steps: 1024
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.4045154182528603
    net_arch:
    - 32
    - 32
  use_sde: true
  vf_coef: 0.5
