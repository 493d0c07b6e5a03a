FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.20836902369649524
  ent_coef: 0.0
  gae_lambda: 0.8365063747002015
  gamma: 0.991303808594659
  learning_rate: 0.00020179503987185888
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 1024
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.6841444450231857
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
