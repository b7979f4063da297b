# ppo-residual-lqg-track-cmd (issue 24): ppo_residual_lqg_track.yml with the magnets off in a
# quarter of the training episodes.
#
#   furuta train --algo ppo --env FurutaNav-v0 --residual lqg-track \
#     --hyperparams agents/hyperparams/ppo_residual_lqg_track_cmd.yml --seed K
#   python -m experiments.studies.seed_gate RUN [RUN ...]
#
# The one change to ppo_residual_lqg_track.yml (see its header for the rest: lqg-track base,
# privileged critic, tracking reward, log_std_init -3.5, lin_6e-4, 300k steps):
# * param_mixture w0: [0.0, 0.25] (furuta_gym.config): after the w0 draw in [0, 0.015], the
#   magnets are off (w0 = 0) in a quarter of the episodes. That recipe fails the seed gate on
#   seeds 0 and 1 only with the magnets off (w0 -100 %: 1.302x and 1.311x their nominal
#   tracking, bar 1.3x), where only the command's feedforward moves the disk: the actor cannot
#   see the magnets' strength and settles for the average over the drawn w0, in which w0 = 0 is
#   an end point of the range (no mass). The mixture gives that condition a quarter of the
#   training mass.
# Tried first and not kept: a filtered command in the actor's observation (command_filter:
# 1.0 s, furuta_gym.observation): seed 0 1.456x (worse), seed 1 1.259x.
# GATE (filled in below)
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
      w0: [0.0, 0.5]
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
