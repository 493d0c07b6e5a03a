# RecurrentPPO (sb3-contrib, LSTM policy) hyperparameters for FlutterSuppression-v0 with
# observation="sensors", in rl-baselines3-zoo's format:
#
#   flutter-bench train --algo recurrent-ppo --obs sensors --seed 0 --out runs/rppo-sensors
#
# Why a recurrent agent: the sensors observation (4 accelerometers, δ, δ̇) does not hold the
# state; a memoryless policy cannot reconstruct the flutter mode's phase, a Kalman filter
# (lqg-sensors) or an LSTM can.  The other values are ppo.yml's (explained there), with:
# - lstm_hidden_size 64, one layer, a separate critic LSTM: as small as the MLP's layers.
# - n_steps 128 with 64 copies, minibatches of 4096, 5 epochs (ppo.yml's update shape): the
#   LSTM is trained on 128-step (0.26 s) sequences, about three flutter periods (0.09 s).
#   With 16 copies x 256 steps, minibatches of 512 and 10 epochs it trained at about 0.4 k
#   steps/s on this 2-core machine, with these at 3.7 k (65 536 steps of
#   `flutter-bench train --algo recurrent-ppo --obs sensors`, wall time).
FlutterSuppression-v0:
  n_envs: 64
  n_timesteps: !!float 6e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 128
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5, lstm_hidden_size=64, n_lstm_layers=1)"
