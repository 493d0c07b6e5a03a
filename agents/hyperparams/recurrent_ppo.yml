# RecurrentPPO (sb3-contrib, LSTM policy) hyperparameters for FlutterSuppression-v0 with
# observation="sensors", in rl-baselines3-zoo's format:
#
#   flutter-bench train --algo recurrent-ppo --obs sensors --seed 0 --out runs/rppo-sensors
#
# Why a recurrent agent: the sensors observation (4 accelerometers, δ, δ̇) does not hold the
# state; a memoryless policy cannot reconstruct the flutter mode's phase, a Kalman filter
# (lqg-sensors) or an LSTM can.  The other values are ppo.yml's (explained there), with:
# - lstm_hidden_size 64, one layer, a separate critic LSTM: as small as the MLP's layers.
# - n_steps 256 with 16 copies: the LSTM is trained on 256-step (0.5 s) sequences, several
#   flutter periods (0.09 s).
FlutterSuppression-v0:
  n_envs: 16
  n_timesteps: !!float 6e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5, lstm_hidden_size=64, n_lstm_layers=1)"
