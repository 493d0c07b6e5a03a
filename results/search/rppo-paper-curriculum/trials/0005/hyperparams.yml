FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.16395217712416166
  ent_coef: 0.0
  gae_lambda: 0.8397851190966749
  gamma: 0.9819763747712491
  learning_rate: 9.896273922451968e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 8
  n_steps: 512
  n_timesteps: 1000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpLstmPolicy
  policy_kwargs:
    log_std_init: -2.786804389107255
    lstm_hidden_size: 128
    n_lstm_layers: 1
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
