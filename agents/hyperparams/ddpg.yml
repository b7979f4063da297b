# DDPG on the Furuta pendulum, in rl-baselines3-zoo's format. Not tuned: a starting point
# (normalized observations, small networks), checked only to run.
FurutaHold-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"

FurutaNav-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"

# Not tuned: the Nav settings, for FurutaSwingUp-v0 (issue 16).
FurutaSwingUp-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  buffer_size: 300000
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 1
  learning_rate: !!float 1e-3
  gamma: 0.99
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"

