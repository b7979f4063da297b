# ppo-residual-lqg-quick (issue 24 item 6): what `furuta compare --quick` (`make run`) trains
# to show that training works, PPO learning a residual on lqg on FurutaNav-v0:
#
#   furuta train --algo ppo --env FurutaNav-v0 --residual lqg \
#     --hyperparams agents/hyperparams/ppo_residual_lqg_quick.yml --seed 0
#
# 98,304 steps (24 updates of 8 envs x 512 steps), 18-23 s alone on a core
# (`furuta train`, shared cores; the issue's budget: <= 40 s). The env it trains on
# is the task the quick scenarios score (holding, pulses, the operator, the sweeps), so it
# never plays a scenario of a task it has not seen (the former quick run, PPO on
# FurutaHold-v0 for 60k steps, fell in 0.94 of the conditions). The robust recipe of
# ppo.yml#FurutaNav-v0 (mask_theta1, history 3, domain randomization over the Monte Carlo
# ranges, sensors and actuator randomized), with these changes:
# * the base is lqg (a Kalman filter on the delay-augmented plant fed the torque applied, and
#   discrete LQR), which already holds and navigates every quick scenario but the
#   no-magnet, +200 % magnet and 10 mrad levels; the residual starts at ~0 (SB3's last actor
#   layer is initialized with gain 0.01), so training starts from lqg and the board's lqg
#   row is where it started;
# * reward_weights: tracking (furuta_gym.config.REWARD_PRESETS): the operator's target, which
#   the policy never sees, weighs 0.8 at 45°, so tracking is worth learning;
# * log_std_init -3 (σ ≈ 0.05 of the torque limit): lqg's torques are ~1 % of the limit, and
#   σ ≈ 0.14 (-2) let one seed in three lose the pulse train's agreement in this budget;
# * 8 envs x 512 steps and minibatches of 512: 24 updates in the budget.
# What it changes (docs/site/training.md, the quick board): seed 0 tracks the operator at
# 16.8° against lqg's 17.8° at the same torque, navigates where lqg does but for one Monte
# Carlo episode of 8, and lets the disk drift further without the magnets (45° against 37°);
# seeds 1 and 2 track 17.2° and 18.4° (no seed falls): the residual's gain is small and not
# yet reliable across seeds.
FurutaNav-v0:
  n_timesteps: 98304
  policy: MlpPolicy
  n_envs: 8
  normalize: "dict(norm_obs=True, norm_reward=True)"
  env_kwargs:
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
    reward_weights: tracking
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.0)"
