# ppo-residual-lqg-track-cmd (issue 24): ppo_residual_lqg_track.yml with the magnets off in
# three quarters of the training episodes. Passes issue 24's seed gate on seeds 0-4.
#
#   furuta train --algo ppo --env FurutaNav-v0 --residual lqg-track \
#     --hyperparams agents/hyperparams/ppo_residual_lqg_track_cmd.yml --seed K --out runs/cmd-sK
#   python -m experiments.studies.seed_gate runs/cmd-s0 runs/cmd-s1 runs/cmd-s2 runs/cmd-s3 \
#     runs/cmd-s4 lqg-track hinf --jobs 1
#
# The one change to ppo_residual_lqg_track.yml (see its header for the rest: lqg-track base,
# privileged critic, tracking reward, log_std_init -3.5, lin_6e-4, 300k steps):
# * param_mixture w0: [0.0, 0.75] (furuta_gym.config): after the w0 draw in [0, 0.015], the
#   magnets are off (w0 = 0) in 3/4 of the episodes (w0 is still drawn over the range in the
#   other quarter). That recipe fails the gate on seeds 0 and 1 only with the magnets off
#   (w0 -100 %: 1.302x and 1.311x their nominal tracking, bar 1.3x), where only the command's
#   feedforward moves the disk; in it w0 = 0 is an end point of the range, with no mass.
# Gate of the final models (protocol v3; no fall anywhere, navigated 1.00 of the nominal
# operator episodes in every seed):
#   seed  operator tracking  torque       MC navigated  no magnets / nominal  other levels
#   0     15.8 deg           0.0034 N.m   0.41          1.217                 <= 1.02
#   1     15.6 deg           0.0032 N.m   0.38          1.233                 <= 1.02
#   2     15.8 deg           0.0033 N.m   0.69          1.249                 <= 1.02
#   3     15.8 deg           0.0033 N.m   0.52          1.247                 <= 1.02
#   4     15.8 deg           0.0033 N.m   0.46          1.227                 <= 1.02
#   (lqg-track: 15.8 deg, 0.0032 N.m, 0.48, 1.275.) Pooled tracking 15.75 deg (0.94x hinf):
#   the tracking target (<= 0.8x hinf) is missed. 71-105 s of training per seed (shared cores).
# Also tried (docs/site/training.md): a share of 0.25 (3 of 4 seeds pass) and 0.5 (4 of 5;
# 5 of 5 with each run's best/), and a filtered command in the actor's observation
# (command_filter, furuta_gym.observation), alone or with the mixture: not kept.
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
    param_mixture:
      w0: [0.0, 0.75]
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
