FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.1088459257120766
  ent_coef: 0.0
  gae_lambda: 0.9443943761983092
  gamma: 0.9977253723183614
  learning_rate: lin_0.00027293465324585526
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.7109249281224694
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
