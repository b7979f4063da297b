# PPO on the Furuta pendulum, in rl-baselines3-zoo's format (the zoo reads this file unchanged).
#
# Tuned for FurutaHold-v0 on a 2-core CPU (~2 min, see the README). What mattered:
# * VecNormalize (observations and rewards): θ2 ~ 1e-3 rad sits next to an unbounded θ1.
# * log_std_init -1 (σ ≈ 0.37): the torques balancing needs are 1-7 % of the limit, and
#   the default σ = 1 mostly saturates the motor.
# * Small networks (64, 64) and 8 envs x 256 steps per update: collection is cheap in the
#   batched env, so the 10 epochs of minibatch updates set the pace (~3000 steps/s).
# It holds after ~30k steps; the rest of the budget refines it.
FurutaHold-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# Not tuned: the Hold settings with a larger budget.
FurutaNav-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# FurutaSwingUp-v0 (issue 16): the Hold settings, with the exploration noise σ ≈ 0.6
# (log_std_init -0.5: pumping needs the full torque, holding a few %) and a longer
# discount horizon (γ = 0.995, ~2 s: a swing takes ~1.1 s).
FurutaSwingUp-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-0.5)"
