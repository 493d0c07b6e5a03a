FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.15265558134279064
  ent_coef: 0.0
  gae_lambda: 0.9032306943511063
  gamma: 0.960513498386033
  learning_rate: 0.0024867908548736562
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 9
  n_steps: 256
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.5857216921005313
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
