"""The errors of the agents package: all ValueErrors with one-line messages."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "HyperparamError",
    "RunError",
    "TrainingDiverged",
    "TrainingInterrupted",
]


class ConfigError(ValueError):
    """A training configuration that cannot run (bad algorithm, env, budget, options...)."""


class HyperparamError(ConfigError):
    """A hyperparameter file or entry that cannot be used."""


class RunError(ValueError):
    """A run directory, model or metadata that cannot be used."""


class TrainingInterrupted(KeyboardInterrupt):
    """Training was interrupted (Ctrl-C or SIGTERM) after its checkpoint was saved.

    Attributes
    ----------
    run_dir : Path
        The run; ``furuta train --resume run_dir`` continues it.
    checkpoint : Path
        The checkpoint just written.
    timesteps_done : int
        Env steps trained so far.
    terminated : bool
        SIGTERM, not Ctrl-C, interrupted it (the CLI exits 143, not 130).
    """

    def __init__(self, run_dir, checkpoint, timesteps_done: int, terminated: bool = False) -> None:
        super().__init__(f"interrupted after {timesteps_done} steps; checkpoint in {checkpoint}")
        self.run_dir = run_dir
        self.checkpoint = checkpoint
        self.timesteps_done = timesteps_done
        self.terminated = terminated


class TrainingDiverged(RuntimeError):
    """The network diverged (non-finite weights, invalid action distribution); nothing saved.

    Attributes
    ----------
    run_dir : Path
    checkpoint : Path or None
        The last good checkpoint (kept), or None if none was written.
    timesteps_done : int
        Env steps when the divergence was found.
    """

    def __init__(self, run_dir, checkpoint, timesteps_done: int) -> None:
        kept = (
            f"the last good checkpoint is {checkpoint} ({int(checkpoint.name)} steps)"
            if checkpoint is not None
            else "no checkpoint was saved before it"
        )
        super().__init__(
            f"training diverged (non-finite weights or an invalid action distribution) by "
            f"{timesteps_done} steps; "
            f"nothing of it was saved, {kept}; lower the learning rate"
        )
        self.run_dir = run_dir
        self.checkpoint = checkpoint
        self.timesteps_done = timesteps_done
