# PPO on the Furuta pendulum, in rl-baselines3-zoo's format (the zoo reads this file unchanged).
#
# Tuned for FurutaHold-v0 on a 2-core CPU (~2 min, see docs/site/training.md). What mattered:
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

# The robust recipe (issue 10), ~5 min per seed on 2 cores:
# * mask_theta1: the network never sees the absolute disk angle (the physics does not depend
#   on it; a network that sees it learns a false home at θ1 = 0 and fights the commands).
# * history 3: the last 3 observations and actions, so delays and noise can be filtered.
# * domain randomization per episode over the Monte Carlo scenario's ranges (every ±25 %
#   parameter, up to 20 g at the MDC attachment, Coulomb friction, magnet strength), plus the
#   sensors and the actuator: encoder noise 0-2 mrad, delay 0-3 steps, torque noise 0-20 mN·m.
# * the env's reward (effort and disk-rate weights 1, every step's reward in [0, 1]).
# * gamma 0.995 (a 2 s horizon at 100 Hz: the disk-pendulum mode is slower than 1 s).
# * 12 envs x 512 steps per update and minibatches of 1024: fewer, larger gradient steps
#   keep PPO's update cost (its bottleneck on a CPU) in the 5-minute budget.
FurutaNav-v0:
  n_timesteps: 1500000
  policy: MlpPolicy
  n_envs: 12
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs: &robust
    mask_theta1: true
    history: 3
    param_ranges:
      m_r: [0.02925, 0.04875]
      m_w: [0.0135, 0.0225]
      L_r: [0.3525, 0.5875]
      y_m: [0.2925, 0.4875]
      R_h: [0.1455, 0.2425]
      J1: [0.00225, 0.00375]
      c1: [0.002625, 0.004375]
      m_a: [0.0, 0.02]
      y_a: [0.30, 0.30]
      c2: [0.0, 0.001]
      w0: [0.0025, 0.0075]
    sensor_ranges:
      angle_noise_std: [0.0, 0.002]
      measurement_delay: [0, 3]
      torque_noise_std: [0.0, 0.02]
  n_steps: 512
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_5e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

# FurutaSwingUp-v0 (issue 16): the Hold settings, with the exploration noise σ ≈ 0.6
# (log_std_init -0.5: pumping needs the full torque, holding a few %) and a longer
# discount horizon (γ = 0.995, ~2 s: a swing takes ~1.1 s), and the robust recipe's
# history and randomization (the θ1 mask left out: the cable limit is on θ1; delay 0-2
# steps, as the Monte Carlo scenario's 0-20 ms). The shipped ppo-residual-swingup is this
# entry with --residual swingup-v1 (~5 min per seed on 2 cores). Plain PPO on it is not
# reliable (measured: seed 0 swung up at 600k steps and forgot it by 2M, seed 1 never by
# 1.8M; without the randomization seed 0 never swung up in 1M).
FurutaSwingUp-v0:
  n_timesteps: 1000000
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
    history: 3
    param_ranges:
      m_r: [0.02925, 0.04875]
      m_w: [0.0135, 0.0225]
      L_r: [0.3525, 0.5875]
      y_m: [0.2925, 0.4875]
      R_h: [0.1455, 0.2425]
      J1: [0.00225, 0.00375]
      c1: [0.002625, 0.004375]
      m_a: [0.0, 0.02]
      y_a: [0.30, 0.30]
      c2: [0.0, 0.001]
    sensor_ranges:
      angle_noise_std: [0.0, 0.002]
      measurement_delay: [0, 2]
      torque_noise_std: [0.0, 0.02]
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-0.5)"
