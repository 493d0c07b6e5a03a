FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.15167143260028526
  ent_coef: 0.0
  gae_lambda: 0.9314811304982857
  gamma: 0.9887761665228628
  learning_rate: lin_0.0010066686943014413
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 5
  n_steps: 512
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.4088473754732669
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
