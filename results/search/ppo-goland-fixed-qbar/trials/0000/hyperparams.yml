FlutterSuppression-v0:
  batch_size: 16384
  clip_range: 0.2851193276585322
  ent_coef: 0.0
  gae_lambda: 0.8804944118743919
  gamma: 0.9766992759668479
  learning_rate: 0.00047298070313598375
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 7
  n_steps: 256
  n_timesteps: 2500000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: false
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.1655297471504484
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
