FlutterSuppression-v0:
  batch_size: 8192
  clip_range: 0.2365356612888961
  ent_coef: 0.0
  gae_lambda: 0.8795175908248581
  gamma: 0.9941003431746802
  learning_rate: 9.049422724066795e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 4
  n_steps: 1024
  n_timesteps: 6000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -0.5328014919305758
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
