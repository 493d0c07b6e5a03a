FlutterSuppression-v0:
  batch_size: 4096
  clip_range: 0.11742585994030814
  ent_coef: 0.0
  gae_lambda: 0.8804944118743919
  gamma: 0.9766992759668479
  learning_rate: 0.00047298070313598375
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 3
  n_steps: 512
  n_timesteps: 1000000.0
  normalize:
    clip_obs: 10.0
    norm_obs: true
    norm_reward: true
  policy: MlpLstmPolicy
  policy_kwargs:
    log_std_init: -3.439344807679023
    lstm_hidden_size: 32
    n_lstm_layers: 1
    net_arch:
    - 64
    - 64
  use_sde: true
  vf_coef: 0.5
