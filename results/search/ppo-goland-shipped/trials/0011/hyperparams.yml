FlutterSuppression-v0:
  batch_size: 1024
  clip_range: 0.170387190331697
  ent_coef: 0.0
  gae_lambda: 0.9713698979087334
  gamma: 0.985745180078816
  learning_rate: 0.0002611223605805498
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 10
  n_steps: 64
  n_timesteps: 8000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.219940545906944
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
