# ppo on FurutaNav-v0: the best of `furuta tune` study 'ppo-residual-lqg-track-FurutaNav-v0'
# (agents/hyperparams/tuned/ppo-residual-lqg-track-FurutaNav-v0.journal), trial 7: validation score -0.5613
# (falls 0, not navigated 0, cost 0.5613
# on 10 validation episodes, seeds from 500000), after 100000 training steps (seed 0).
# Over the base entry of ppo_residual_lqg_track.yml; n_timesteps is the base entry's.
# Train it: furuta train --algo ppo --env FurutaNav-v0 --residual lqg-track --hyperparams agents/hyperparams/tuned/ppo-residual-lqg-track-FurutaNav-v0.yml
FurutaNav-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  privileged_critic: true
  n_envs: 12
  normalize: dict(norm_obs=True, norm_reward=True)
  env_kwargs:
    mask_theta1: true
    history: 3
    param_ranges:
      m_r:
      - 0.02925
      - 0.04875
      m_w:
      - 0.0135
      - 0.0225
      L_r:
      - 0.3525
      - 0.5875
      y_m:
      - 0.2925
      - 0.4875
      R_h:
      - 0.1455
      - 0.2425
      J1:
      - 0.00225
      - 0.00375
      c1:
      - 0.002625
      - 0.004375
      m_a:
      - 0.0
      - 0.02
      y_a:
      - 0.3
      - 0.3
      c2:
      - 0.0
      - 0.001
      w0:
      - 0.0
      - 0.015
    sensor_ranges:
      angle_noise_std:
      - 0.0
      - 0.002
      measurement_delay:
      - 0
      - 3
      torque_noise_std:
      - 0.0
      - 0.02
    reward_weights: tracking
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  gamma: 0.999475
  gae_lambda: 0.999235
  learning_rate: 1.41758e-05
  clip_range: 0.4
  ent_coef: 0.0004894
  policy_kwargs: dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), activation_fn=nn.ReLU,
    log_std_init=-1.8499)
  max_grad_norm: 1.739
