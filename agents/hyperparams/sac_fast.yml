# SAC hyperparameters for FlutterSuppression-v0, the fast shape (rl-baselines3-zoo's format):
#
#   flutter-bench train --algo sac --config agents/hyperparams/sac_fast.yml --out runs/sac-fast
#
# sac.yml's values (the reasons are there) but for speed: 16 copies with one gradient step per
# 16 environment steps and minibatches of 512 (the same 32 replayed samples per environment
# step as sac.yml's 8 copies x 256), and fused Adam.  2.7 k steps/s against sac.yml's 1.3 k
# (python -m benchmarks.timing.speed_train: sac_fast_yml_steps_per_s);
# not the default: one seed trained on the train split with the curriculum learned worse than
# sac.yml's five (README, "Train your own agent").
FlutterSuppression-v0:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': False, 'clip_obs': 10.0}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 10000
  batch_size: 512
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto'
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5, optimizer_kwargs=dict(fused=True))"
