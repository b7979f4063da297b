# ppo-residual-swingup3 (issue 24, item 4): PPO learning a residual on issue 23's swingup,
# on FurutaSwingUp-v0, told its torque limit, trained briefly, kept by validation.
#
#   furuta train --algo ppo --env FurutaSwingUp-v0 --residual swingup \
#     --hyperparams agents/hyperparams/ppo_residual_swingup3.yml --seed K \
#     --eval-episodes 500 --eval-freq 15360 --no-tensorboard
#   furuta evaluate --policy RUN/best --scenario swingup-all
#
# ppo_residual_swingup2.yml (the torque limit drawn per episode in [0.1, 0.3] N·m, its base
# told it; σ 0.22, lr lin_1.5e-4, clip 0.1, 8 x 512 steps per update), with these changes:
# * limit_observation: true: the network is told the limit its base is told, τ/0.2 N·m
#   (agents.residual.limit_column; furuta evaluate gives the base, and so the network, a
#   swingup_torque scenario's limit);
# * n_timesteps 153,600 (was 600,000), and the run's best/ is the agent: training's own
#   evaluation every 15,360 steps on 500 validation episodes (seeds 10,000-10,499, the
#   training env's parameter and sensor draws at 0.2 N·m, disjoint from every scenario's),
#   best/ chosen by the swing-up score (episodes not swung up first).
# Why: on swingup2 the residual learns 0.1 N·m within ~15k-30k steps, and then loses the
# Monte Carlo draws the base swings up as training goes on (seed 1's validation 0.97 at 30k
# steps, 0.89 at 600k); the limit alone lifted seed 1's final swingup-montecarlo from 0.83
# to 0.91 and 0.3 N·m from 0.65 to 0.72, not enough. With 100 validation episodes the pick
# was too noisy (seed 0: 0.91); with 500 every seed passes (docs/site/training.md):
#   seed:                        0     1     2     3     4    (the base swingup)
#   best/ at steps            30720 15360 15360 107520 153600
#   swingup-montecarlo         0.96  0.97  0.95  0.95  0.97   0.97
#   swingup_torque@0.1Nm       0.66  0.95  1     0.73  1      0
#   @0.15 / @0.3 N·m           1/1   1/1   1/1   0.97/0.98 0.93/0.95   1/1
#   every other sweep level    1 (0 at 0.05 N·m, as the base)
# 150-196 s of training per seed (validations included), one seed at a time on shared cores.
FurutaSwingUp-v0:
  limit_observation: true
  n_timesteps: 153600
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
