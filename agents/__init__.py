"""Stable-Baselines3 agents on the Furuta environments.

Train from Python or with ``furuta train``; load a run as a policy with the
baselines' ``predict``/``reset`` interface::

    from agents import TrainConfig, train, load_policy

    run_dir = train(TrainConfig(algo="ppo", env_id="FurutaHold-v0", seed=0))
    policy = load_policy(run_dir)
    action, _ = policy.predict(obs, deterministic=True)

Modules: :mod:`agents.config` (TrainConfig), :mod:`agents.train` (the
training set-up), :mod:`agents.hyperparams` (rl-baselines3-zoo files),
:mod:`agents.policy` (load_policy), :mod:`agents.residual` (residual RL on the
H∞ controller), :mod:`agents.evaluation` (seeded episodes, project metrics),
:mod:`agents.rundir` (the run directory), :mod:`agents.vec_env` (the SB3
VecEnv over the compiled batch).
"""

from agents.config import TrainConfig
from agents.errors import (
    ConfigError,
    HyperparamError,
    RunError,
    TrainingDiverged,
    TrainingInterrupted,
)
from agents.hyperparams import ALGOS
from agents.policy import LoadedPolicy, load_policy
from agents.residual import RESIDUALS
from agents.train import saved_config, train

__all__ = [
    "ALGOS",
    "RESIDUALS",
    "ConfigError",
    "HyperparamError",
    "LoadedPolicy",
    "RunError",
    "TrainConfig",
    "TrainingDiverged",
    "TrainingInterrupted",
    "load_policy",
    "saved_config",
    "train",
]
