FlutterSuppression-v0:
  batch_size: 512
  clip_range: 0.25473317687668545
  ent_coef: 0.0
  gae_lambda: 0.8042998996871371
  gamma: 0.9574529349249484
  learning_rate: 0.0003532006085740677
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 64
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.5843164788448847
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
