# SAC on the Furuta pendulum, in rl-baselines3-zoo's format (the zoo reads this file unchanged).
#
# Tuned for FurutaHold-v0 on a 2-core CPU (~5 min, see docs/site/training.md). What mattered:
# * VecNormalize on the observations (θ2 ~ 1e-3 rad next to an unbounded θ1), not on rewards.
# * target_entropy -3 (the default -1 keeps the exploration noise larger than the torques
#   balancing needs, ~1-7 % of the limit).
# * env_kwargs.reward_weights: the env's own reward barely penalizes effort and disk rate,
#   and SAC's greedy policy then chatters (torque flipping sign every step) or lets the slow
#   disk-pendulum mode swing (±100° over seconds, beyond its ~1 s discount horizon).
#   Training with effort and rate weights of 1.0 (0.05 by default) removes both; a holding
#   policy pays almost nothing for them. Only the training reward changes: the dynamics and
#   the episode end do not, and the evaluation metrics do not use the reward.
# * Small networks and one gradient step per 4 env steps (4 envs): gradient steps dominate
#   SAC's cost on a CPU (~100-150 per second here).
FurutaHold-v0:
  n_timesteps: 100000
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
  policy_kwargs: "dict(net_arch=[64, 64])"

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
  policy_kwargs: "dict(net_arch=[64, 64])"

# FurutaSwingUp-v0 (issue 16): the Hold settings with the swing-up env's own reward (its
# effort and rate weights, 0.05, leave the pumping free), the default target entropy (-1:
# the pumping needs large actions) and γ = 0.995 (a swing takes ~1.1 s).
FurutaSwingUp-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.995
  tau: 0.005
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[64, 64])"
