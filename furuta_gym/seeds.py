"""Reserved seed ranges: training never plays an evaluation or validation episode.

An episode is determined by its reset seed, so a training env reset with an
evaluation seed would train on the very episode it is later scored on.
The seeds are split into two disjoint ranges, checked in code:

* :data:`EVALUATION_SEEDS` = [0, 2³¹): every scored or validation episode
  (the experiments' scenarios, seed bases 100 000-400 000 plus the episode
  index; training's periodic evaluation, 10 000 + i; user scenario files).
* :data:`TRAINING_SEEDS` = [2³¹, 2³²): every seed a training env or a
  learner's RNGs get. :func:`training_seed` maps a run's seed and the steps
  already done (0, or the checkpoint's step count on ``--resume``) into
  it: ``2³¹ + (seed·2²⁴ + steps_done) mod (2³¹ - 2¹⁶)``; the 2¹⁶ left at
  the top is room for env i's seed + i. (The top stays below 2³², the limit
  of ``numpy.random.seed``, which Stable-Baselines3 calls.)
"""

from __future__ import annotations

__all__ = [
    "EVALUATION_SEEDS",
    "MAX_TRAINING_ENVS",
    "TRAINING_SEEDS",
    "check_evaluation_seeds",
    "check_training_seeds",
    "training_seed",
]

EVALUATION_SEEDS = range(0, 2**31)
TRAINING_SEEDS = range(2**31, 2**32)
#: training envs per run the reserved range has room for (env i: training seed + i)
MAX_TRAINING_ENVS = 2**16
_SPAN = len(TRAINING_SEEDS) - MAX_TRAINING_ENVS
_STRIDE = 2**24  # steps between the ranges of consecutive run seeds


def training_seed(seed: int, steps_done: int = 0) -> int:
    """The seed of a training run's envs and RNGs, in :data:`TRAINING_SEEDS`.

    Parameters
    ----------
    seed : int
        The run's seed (``furuta train --seed``), >= 0.
    steps_done : int
        Environment steps already trained (0 at the start; the checkpoint's
        ``num_timesteps`` on resume, so that a resumed run does not replay
        the episodes it started with).
    """
    if seed < 0 or steps_done < 0:
        raise ValueError(f"seed and steps_done must be >= 0, got {seed}, {steps_done}")
    return TRAINING_SEEDS.start + (seed * _STRIDE + steps_done) % _SPAN


def check_training_seeds(first: int, n_envs: int) -> None:
    """Raise ValueError unless the seeds ``first .. first + n_envs - 1`` are training seeds."""
    if not (1 <= n_envs <= MAX_TRAINING_ENVS):
        raise ValueError(f"n_envs must be in [1, {MAX_TRAINING_ENVS}], got {n_envs}")
    if first not in TRAINING_SEEDS or first + n_envs - 1 not in TRAINING_SEEDS:
        raise ValueError(
            f"training seeds {first}..{first + n_envs - 1} leave the reserved training range "
            f"[{TRAINING_SEEDS.start}, {TRAINING_SEEDS.stop}): they could replay evaluation "
            "episodes"
        )


def check_evaluation_seeds(first: int, count: int, what: str = "evaluation") -> None:
    """Raise ValueError unless the seeds ``first .. first + count - 1`` are evaluation seeds."""
    if count < 1:
        raise ValueError(f"{what}: need at least one seed, got {count}")
    if first not in EVALUATION_SEEDS or first + count - 1 not in EVALUATION_SEEDS:
        raise ValueError(
            f"{what} seeds {first}..{first + count - 1} leave the evaluation range "
            f"[0, {EVALUATION_SEEDS.stop}); seeds from {TRAINING_SEEDS.start} on are reserved "
            "for training"
        )
