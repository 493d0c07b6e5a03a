FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.26854773635012674
  ent_coef: 0.0
  gae_lambda: 0.8662506423368572
  gamma: 0.997054064334996
  learning_rate: lin_0.002066623290481118
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.7532518271834721
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
