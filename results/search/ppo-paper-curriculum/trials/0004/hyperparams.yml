FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.2851010326912331
  ent_coef: 0.0
  gae_lambda: 0.9064539185573254
  gamma: 0.9720772187639113
  learning_rate: 0.0016459816525406382
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 6
  n_steps: 512
  n_timesteps: 3000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -1.8511303345670393
    net_arch:
    - 256
    - 256
  use_sde: false
  vf_coef: 0.5
