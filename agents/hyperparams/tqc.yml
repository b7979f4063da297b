# TQC (sb3-contrib: SAC with distributional critics, the top quantiles dropped) on the Furuta
# pendulum, in rl-baselines3-zoo's format (the zoo reads this file unchanged).
#
# Started from sac.yml, whose reasons carry over: observations normalized (not rewards),
# target_entropy -3 (the torques balancing needs are 1-7 % of the limit), the effort and
# disk-rate reward weights at 1 (the env's defaults now; explicit as in sac.yml: with small
# weights the greedy policy chatters or lets the slow disk mode swing), small networks, one
# gradient step per env step of 4 envs.
# TQC's own settings: 2 critics of 25 quantiles, 2 dropped per critic (the paper's default
# for most tasks). What it reaches on FurutaHold-v0, and at what cost: docs/site/training.md.
FurutaHold-v0:
  n_timesteps: 60000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    reward_weights: {effort: 1.0, rate: 1.0}
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.005
  ent_coef: auto
  target_entropy: -3.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_quantiles=25, n_critics=2)"

# Not tuned: the Hold settings with a larger budget.
FurutaNav-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    reward_weights: {effort: 1.0, rate: 1.0}
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.005
  ent_coef: auto
  target_entropy: -3.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_quantiles=25, n_critics=2)"

# Not tuned: the Nav settings, for FurutaSwingUp-v0 (issue 16).
FurutaSwingUp-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs:
    reward_weights: {effort: 1.0, rate: 1.0}
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  tau: 0.005
  ent_coef: auto
  target_entropy: -3.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs: "dict(net_arch=[64, 64], n_quantiles=25, n_critics=2)"
