FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.2113826271828645
  ent_coef: 0.0
  gae_lambda: 0.8937551359800541
  gamma: 0.964377691846671
  learning_rate: 0.000590153698347838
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
    log_std_init: -0.6917862483860913
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
