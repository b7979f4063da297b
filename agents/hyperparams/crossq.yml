# CrossQ (sb3-contrib: SAC without target networks, batch renormalization in the critics)
# on the Furuta pendulum, in rl-baselines3-zoo's format (the zoo reads this file unchanged).
#
# Started from sac.yml (observations normalized, target_entropy -3, the effort and
# disk-rate reward weights at 1 (the env's defaults now), 4 envs, one gradient step per env
# step). CrossQ's own settings: the actor updated every 3rd critic step (policy_delay, its
# default), and a wider critic than the actor, as CrossQ wants, but 256 wide instead of the
# paper's 1024 to keep gradient steps affordable on 2 CPU cores.
# What it reaches on FurutaHold-v0, and at what cost: docs/site/training.md.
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
  ent_coef: auto
  target_entropy: -3.0
  policy_delay: 3
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"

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
  ent_coef: auto
  target_entropy: -3.0
  policy_delay: 3
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"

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
  ent_coef: auto
  target_entropy: -3.0
  policy_delay: 3
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))"
