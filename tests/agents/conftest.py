"""Tiny training budgets for the agents tests (a few hundred steps each).

Tests get the helpers through the ``kit`` fixture (with ``--import-mode=importlib``
a conftest is not importable).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback

from agents import TrainConfig

torch.set_num_threads(1)

#: per algorithm: hyperparameter overrides that make a few hundred steps do real updates
TINY = {
    "ppo": {"n_steps": 32, "batch_size": 32, "n_epochs": 2},
    "a2c": {"n_steps": 8},
    "sac": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "td3": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "ddpg": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "tqc": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "crossq": {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000},
    "ppo_lstm": {"n_steps": 32, "batch_size": 32, "n_epochs": 2},
}


def tiny_config(algo: str, out: Path, **changes: Any) -> TrainConfig:
    """A TrainConfig that trains ``algo`` for 256 steps on 2 envs, quietly."""
    fields: dict[str, Any] = {
        "algo": algo,
        "timesteps": 256,
        "n_envs": 2,
        "seed": 3,
        "out": out,
        "overrides": dict(TINY[algo]),
        "progress_bar": False,
        "tensorboard": False,
        "eval_freq": 0,
        "n_eval_episodes": 2,
        "checkpoint_freq": 0,
    }
    fields.update(changes)
    return TrainConfig(**fields)


def sample_observations(n: int = 64, seed: int = 0) -> np.ndarray:
    """Plausible Furuta observations [θ1, θ2, θ̇1, θ̇2, c], float32."""
    rng = np.random.default_rng(seed)
    obs = np.column_stack(
        [
            rng.uniform(-1.0, 1.0, n),
            rng.uniform(-0.05, 0.05, n),
            rng.uniform(-0.5, 0.5, n),
            rng.uniform(-0.5, 0.5, n),
            rng.choice([-1.0, 0.0, 1.0], n),
        ]
    )
    return obs.astype(np.float32)


class Grab(BaseCallback):
    """Keeps a reference to the live model (and what it had when learning started)."""

    def __init__(self) -> None:
        super().__init__()
        self.start_timesteps: int | None = None
        self.start_buffer: int | None = None

    def _on_training_start(self) -> None:
        self.start_timesteps = int(self.model.num_timesteps)
        buffer = getattr(self.model, "replay_buffer", None)
        self.start_buffer = None if buffer is None else int(buffer.size())

    def _on_step(self) -> bool:
        return True


class InterruptAt(BaseCallback):
    """Raises KeyboardInterrupt (as Ctrl-C would) once ``steps`` env steps are done."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.steps:
            raise KeyboardInterrupt
        return True


@pytest.fixture(scope="session")
def kit() -> SimpleNamespace:
    """tiny_config, sample_observations, Grab and InterruptAt."""
    return SimpleNamespace(
        tiny_config=tiny_config,
        sample_observations=sample_observations,
        Grab=Grab,
        InterruptAt=InterruptAt,
    )
