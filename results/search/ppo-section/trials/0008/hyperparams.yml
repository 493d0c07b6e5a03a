FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.22080947048214822
  ent_coef: 0.0
  gae_lambda: 0.8441211707930842
  gamma: 0.9952709077557412
  learning_rate: lin_0.0002129272651382598
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 5
  n_steps: 256
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.5211042662016747
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
