# RecurrentPPO (sb3-contrib: PPO with an LSTM; rl-baselines3-zoo calls it ppo_lstm) on the
# Furuta pendulum, in the zoo's format (the zoo reads this file unchanged).
#
# Started from ppo.yml (observations and rewards normalized, log_std_init -1, 8 envs x 256
# steps), with a small LSTM (32 units) in front of the actor only: the memory is meant to
# stand in for an observation history (delays, velocity filtering), and each LSTM step costs
# time on the CPU. The loaded policy keeps its LSTM state between calls (agents.policy).
# What it reaches on FurutaHold-v0, and at what cost: docs/site/training.md.
FurutaHold-v0:
  n_timesteps: 200000
  policy: MlpLstmPolicy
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
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=32, enable_critic_lstm=False, shared_lstm=False, log_std_init=-1.0)"

# Not tuned: the Hold settings with a larger budget.
FurutaNav-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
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
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=32, enable_critic_lstm=False, shared_lstm=False, log_std_init=-1.0)"

# Not tuned: the Nav settings, for FurutaSwingUp-v0 (issue 16).
FurutaSwingUp-v0:
  n_timesteps: 1000000
  policy: MlpLstmPolicy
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
  policy_kwargs: "dict(net_arch=[64, 64], lstm_hidden_size=32, enable_critic_lstm=False, shared_lstm=False, log_std_init=-1.0)"
