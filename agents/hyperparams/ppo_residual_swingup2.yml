# ppo-residual-swingup2 (issue 24, item 4): PPO learning a residual on issue 23's swingup
# (the torque law on the reduced energy and its lqg-catch), on FurutaSwingUp-v0.
#
#   furuta train --algo ppo --env FurutaSwingUp-v0 --residual swingup \
#     --hyperparams agents/hyperparams/ppo_residual_swingup2.yml --seed K
#
# ppo.yml#FurutaSwingUp-v0's recipe (history 3, domain randomization over the Monte Carlo
# ranges, sensors and actuator randomized), with these changes:
# * the base is swingup (its catch's Kalman filter fed the torque applied, agents.residual);
# * torque_limit_range [0.1, 0.3] N·m: the torque limit drawn per episode, as the
#   swingup_torque scenarios set it; each episode's base is told its limit (as furuta
#   evaluate tells it a scenario's), the network is not;
# * log_std_init -1.5 (σ ≈ 0.22 of the limit), learning_rate lin_1.5e-4 and clip_range 0.1:
#   the base already swings up 0.97 of swingup-montecarlo, so smaller, more careful updates;
# * 8 envs x 512 steps per update, minibatches of 512 (half the gradient steps of ppo.yml's
#   entry), 600k steps: ~5 min per seed on shared cores.
# Chosen on seed 0 among seven variants (docs/site/training.md). Not shipped: its seeds 0-4
# swing up 0.83-0.92 of swingup-montecarlo (the base 0.97, the target 0.95), 0.98-1 at 0.1 N·m
# (the base 0), but lose 0.3 N·m or R_h -25 % (cable hits, or never caught).
FurutaSwingUp-v0:
  n_timesteps: 600000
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
    torque_limit_range: [0.1, 0.3]
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_1.5e-4
  clip_range: 0.1
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.5)"
