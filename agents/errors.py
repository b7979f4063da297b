"""The errors of the agents package: all ValueErrors with one-line messages."""

from __future__ import annotations

__all__ = ["ConfigError", "HyperparamError", "RunError", "TrainingInterrupted"]


class ConfigError(ValueError):
    """A training configuration that cannot run (bad algorithm, env, budget, options...)."""


class HyperparamError(ConfigError):
    """A hyperparameter file or entry that cannot be used."""


class RunError(ValueError):
    """A run directory, model or metadata that cannot be used."""


class TrainingInterrupted(KeyboardInterrupt):
    """Training was interrupted (Ctrl-C) after its checkpoint was saved.

    Attributes
    ----------
    run_dir : Path
        The run; ``furuta train --resume run_dir`` continues it.
    checkpoint : Path
        The checkpoint just written.
    timesteps_done : int
        Env steps trained so far.
    """

    def __init__(self, run_dir, checkpoint, timesteps_done: int) -> None:
        super().__init__(f"interrupted after {timesteps_done} steps; checkpoint in {checkpoint}")
        self.run_dir = run_dir
        self.checkpoint = checkpoint
        self.timesteps_done = timesteps_done
