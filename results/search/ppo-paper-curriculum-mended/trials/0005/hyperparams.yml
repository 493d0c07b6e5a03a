FlutterSuppression-v0:
  batch_size: 2048
  clip_range: 0.15454286741854126
  ent_coef: 0.0
  gae_lambda: 0.8430556545670629
  gamma: 0.9674290812423374
  learning_rate: lin_0.00029804183116579524
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 128
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.6230318687493543
    net_arch:
    - 64
    - 64
  use_sde: false
  vf_coef: 0.5
