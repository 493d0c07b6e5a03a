# PPO hyperparameters for FlutterSuppression-v0, in rl-baselines3-zoo's format:
#
#   python -m rl_zoo3.train --algo ppo --env FlutterSuppression-v0 --gym-packages flutter_env \
#       --conf-file agents/hyperparams/ppo.yml
#
# trains with them (rl-zoo steps a DummyVecEnv of single environments; `flutter-bench train`
# reads the same entry and steps the batched twin, measured by `python -m benchmarks.timing.speed_train`).  Add
# `--env-kwargs observation:"'full'"` for the full-state agent.
#
# Why these values:
# - log_std_init -1.5 (initial action noise std 0.22 of the position limit): a working law uses
#   about 0.47 of the position limit rms at 1 m/s of gust (the partial-state LQR law on
#   newsom: 5.6 deg of the paper's 12 deg), so the noise explores around what a stabilising law commands
#   instead of banging the surface from stop to stop, which is what PPO's default std of 1
#   (log_std 0) does; a too-wide initial noise was found to halve the performance of learned
#   flutter laws in earlier learned-vs-LQR flutter studies.
# - normalize: the observations span 1e-4 (q̇) to 1e3 (q̈, 1/s²); VecNormalize puts them on
#   one scale (statistics saved with the model and frozen at evaluation).
# - gamma 0.99: a horizon of about 100 steps (0.2 s), longer than the flutter mode's
#   e-folding time at 1.5 x q̄_F (1/13.2 s = 38 steps on newsom), so divergence is felt early.
#   Not near q̄_F, where the flutter mode grows over seconds: trained with q̄ drawn from 1.0-2.0
#   x q̄_F from the start, most samples come from long low-q̄ episodes whose divergence lies
#   beyond this horizon, and the agent learns to command nothing (measured: 0 % validation
#   survival in 6 M steps, `flutter-bench sweep --no-curriculum`, the study in
#   results/study-no-curriculum/).  The sweep therefore trains with a curriculum
#   (`flutter-bench sweep --curriculum 1.5:0.5`, the default): q̄ fixed at 1.5 x q̄_F until
#   half the design-point evaluation episodes survive, then drawn from the range.
# - linear learning-rate decay: late updates refine the nearly linear law instead of
#   shaking it.
# - n_envs 64 x n_steps 128 = 8192 samples an update, 2 minibatches of 4096, 5 epochs: PPO's
#   update is most of its time, and large minibatches make it cheap on a CPU (one thread:
#   16 x 256, batch 512, 10 epochs ran at 12.7 k steps/s, these at 53 k).  The rollout of 128
#   steps (0.26 s) is longer than the flutter mode's e-folding time, so GAE still sees
#   divergence.  Not worse for it: 6 M steps of ppo-partial at Mach 0.9 with these settings
#   survive 16 of 20 60-s episodes (the earlier settings' shipped policy: 11 of 20), and a
#   learning rate of lin_1e-3 gave the same 16 of 20 (`flutter-bench evaluate
#   --controller ppo:RUN/best --episodes 20 --duration 60`).
FlutterSuppression-v0:
  n_envs: 64
  n_timesteps: !!float 6e6
  policy: 'MlpPolicy'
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
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"

# FlutterGoland-v0 (the Goland wing at 1.3 x q̄_F, limits 2 deg and 200 deg/s): the entry every
# run on the Goland wing reads (agents.learners.run_config.hyperparams_entry).  The paper wing's
# entry learns nothing there (0 % in 6 M steps, the former ppo-goland): its discount horizon,
# 1/(1 - gamma) = 100 steps = 0.2 s, is shorter than the Goland wing's open-loop time to
# divergence (0.6-1.0 s: the flutter mode grows at 6.8 /s, half the paper wing's 13.2 /s, from
# a gust-driven start), so the divergence penalty reaches almost no sampled state and the
# return cannot tell a law that delays divergence from one that does not.  gamma 0.998 (500
# steps = 1 s) with GAE lambda 0.98 and 512-step rollouts (1 s, one time to divergence) carry it:
# chosen among five candidates on validation records (16 x 10 s at the task's condition, seeds
# 10000 on; docs/decisions.md, "Goland's horizon"), the chosen one survives all 16 from 3 M
# steps on.  Everything else is the paper wing's entry.
FlutterGoland-v0:
  n_envs: 64
  n_timesteps: !!float 8e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True, 'clip_obs': 10.0}"
  n_steps: 512
  batch_size: 4096
  n_epochs: 5
  gamma: 0.998
  gae_lambda: 0.98
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
