# ppo-residual-lqg-track (issue 24): PPO learning a residual on lqg-track, on FurutaNav-v0.
#
#   furuta train --algo ppo --env FurutaNav-v0 --residual lqg-track \
#     --hyperparams agents/hyperparams/ppo_residual_lqg_track.yml --seed K
#
# The robust recipe of ppo.yml#FurutaNav-v0 (mask_theta1, history 3, domain randomization over
# the Monte Carlo ranges, sensors and actuator randomized), with four changes:
# * the base is lqg-track (a Kalman filter fed the torque applied, and the command's
#   disk-velocity feedforward), which already holds and tracks; the residual starts at ~0
#   (SB3's last actor layer is initialized with gain 0.01), so training starts from it;
# * reward_weights: tracking (furuta_gym.config.REWARD_PRESETS): the operator's target, which the
#   policy never sees, weighs 0.8 at 45° (15° against 10° RMS: 99 of return per 20 s episode);
# * log_std_init -2 (σ ≈ 0.14 of the torque limit): lqg-track's torques are ~1 % of the limit;
# * learning_rate lin_3e-4 and 300k steps (the base is good: a smaller, shorter correction).
# Not shipped (docs/site/training.md): on seeds 0-4 nothing falls and Monte Carlo navigated
# rises from the base's 0.18 to 0.73-0.79, but the operator tracking worsens to 17.9-20.9°
# (the base: 15.4°), seed 0 navigates 0.86 of the nominal operator episodes, and without the
# magnets every seed's disk runs away: the critic cannot see the target (explained variance
# ~0), so the updates drift away from the base's feedforward.
FurutaNav-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  privileged_critic: true
  n_envs: 12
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
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-2.0)"
