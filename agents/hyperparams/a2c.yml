# A2C on the Furuta pendulum, in rl-baselines3-zoo's format. Not tuned: a starting point
# (normalized observations, small networks), checked only to run.
FurutaHold-v0:
  n_timesteps: 200000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 8
  gamma: 0.99
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  use_rms_prop: true
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

FurutaNav-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 8
  gamma: 0.99
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  use_rms_prop: true
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# Not tuned: the Nav settings, for FurutaSwingUp-v0 (issue 16).
FurutaSwingUp-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 8
  gamma: 0.99
  gae_lambda: 0.9
  learning_rate: lin_7e-4
  ent_coef: 0.0
  use_rms_prop: true
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

