# ppo-residual-lqg-track (issue 24): PPO learning a residual on lqg-track, on FurutaNav-v0.
#
#   furuta train --algo ppo --env FurutaNav-v0 --residual lqg-track \
#     --hyperparams agents/hyperparams/ppo_residual_lqg_track.yml --seed K
#
# The robust recipe of ppo.yml#FurutaNav-v0 (mask_theta1, history 3, domain randomization over
# the Monte Carlo ranges, sensors and actuator randomized), with these changes:
# * the base is lqg-track (a Kalman filter fed the torque applied, and the command's
#   disk-velocity feedforward), which already holds and tracks; the residual starts at ~0
#   (SB3's last actor layer is initialized with gain 0.01), so training starts from it;
# * reward_weights: tracking (furuta_gym.config.REWARD_PRESETS): the operator's target, which the
#   policy never sees, weighs 0.8 at 45° (15° against 10° RMS: 99 of return per 20 s episode);
# * privileged_critic: true (agents/privileged.py): the critic also sees wrap(θ1 − target)/45°,
#   the true θ1, θ̇1, θ2, θ̇2 and the magnets' tilt w (training only; the actor, the only part
#   saved, sees the standard observation): explained variance 0.65-0.70 (previous lqg-track:
#   0.69-0.71; 0.45-0.57 without);
# * log_std_init -3.5 (σ ≈ 0.03 of the torque limit; lqg-track's torques are ~2 % of it);
# * w0 drawn in [0, 0.015] (the magnets off to 3× nominal: the w0 sweep's range, so that
#   sweep is not held out for this recipe), not the Monte Carlo's [0.0025, 0.0075];
# * learning_rate lin_6e-4 and 300k steps.
# Not shipped (docs/site/training.md). Retrained unchanged on issue 23's planned-reference
# lqg-track: on seeds 0-4 nothing falls (nominal, Monte Carlo, sweeps), every seed navigates
# 1.00 and tracks like its base (15.7-15.9°; the base 15.8°), but 3 of 5 pass the seed gate
# (python -m experiments.studies.seed_gate): with the magnets off seeds 0 and 1 track 1.302×
# and 1.311× their nominal (bar 1.3×; the base itself: 1.275×). (On the previous lqg-track,
# a plain-step reference: 1 of 5 passed.)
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
      w0: [0.0, 0.015]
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
  learning_rate: lin_6e-4
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-3.5)"
