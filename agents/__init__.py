"""Stable-Baselines3 agents on the Furuta environments.

Train from Python or with ``furuta train``; load a run as a policy with the
baselines' ``predict``/``reset`` interface::

    from agents import TrainConfig, train, load_policy

    run_dir = train(TrainConfig(algo="ppo", env_id="FurutaHold-v0", seed=0))
    policy = load_policy(run_dir)
    action, _ = policy.predict(obs, deterministic=True)

What this room holds: :mod:`agents.config` (TrainConfig), :mod:`agents.train`
(the training set-up), :mod:`agents.hyperparams` (rl-baselines3-zoo files),
:mod:`agents.policy` (load_policy), :mod:`agents.policy_format` (the safe format),
:mod:`agents.residual` (residual RL on a baseline), :mod:`agents.privileged` (a
critic that sees privileged features in training), :mod:`agents.evaluation`
(seeded episodes, project metrics), :mod:`agents.rundir` (the run directory),
:mod:`agents.vec_env` (the SB3 VecEnv over the compiled batch),
:mod:`agents.linearize`, :mod:`agents.tune` (Optuna), :mod:`agents.onnx_export` (a policy
as one ONNX graph) and :mod:`agents.pretrained`
(the shipped agents). A loaded agent is a :class:`furuta_gym.policy.Policy`.

What it may import: :mod:`furuta_gym` and :mod:`baselines` (checked by
``lint-imports`` and tests/test_imports.py). The public names below are imported on
first use, so ``agents.hyperparams`` (``furuta train --help``) loads no SB3 or torch.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

#: public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``agents.hyperparams.ALGOS`` is readable (``furuta train --help``) without SB3 and torch.
_LAZY = {
    "TrainConfig": "agents.config",
    "ConfigError": "agents.errors",
    "HyperparamError": "agents.errors",
    "RunError": "agents.errors",
    "TrainingDiverged": "agents.errors",
    "TrainingInterrupted": "agents.errors",
    "ALGOS": "agents.hyperparams",
    "LoadedPolicy": "agents.policy",
    "load_policy": "agents.policy",
    "RESIDUALS": "agents.residual",
    "saved_config": "agents.train",
    "train": "agents.train",
}

if TYPE_CHECKING:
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


def __getattr__(name: str) -> Any:
    """Import a public name's module on first use (PEP 562)."""
    if name not in _LAZY:
        raise AttributeError(f"module 'agents' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """``agents.train`` stays the function when the submodule of that name is imported.

    Importing a submodule binds it on its package; the eager ``__init__`` this
    replaces rebound ``train`` to the function afterwards, and so does this.
    The submodule stays importable (``from agents.train import ...``).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if name == "train" and isinstance(value, types.ModuleType):
            value = value.train
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
