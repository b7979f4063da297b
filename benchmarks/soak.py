"""A soak test: the vector env stepped for a long time with random actions.

:func:`soak` steps ``gymnasium.make_vec(env_id, num_envs)`` (the native vector
env, autoreset) with random actions -- half of the rows at a random maximal
torque (±1), half uniform in [-1, 1], redrawn every step -- under the
randomized-plant and noisy-sensor options that stress it most, and counts the
non-finite observations and rewards, the diverged steps and the episodes,
and measures the resident memory (RSS) after a warm-up and at the end: a
leak shows as growth, a numerical hole as a non-finite count.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["SOAK_OPTIONS", "rss_mb", "soak"]

#: env options of the soak: domain randomization, noise, delay, the operator's commands
SOAK_OPTIONS: dict[str, Any] = {
    "commands": "telegraph",
    "param_ranges": {"m_w": (0.012, 0.024), "c1": (0.002, 0.006)},
    "angle_noise_std": 1e-3,
    "torque_noise_std": 0.01,
    "measurement_delay": 2,
}


def rss_mb() -> float | None:
    """The current resident memory of this process, MB (Linux: /proc/self/statm)."""
    import os

    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def soak(
    steps: int,
    *,
    num_envs: int = 1024,
    env_id: str = "FurutaNav-v0",
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Step ``num_envs`` envs with random actions until ``steps`` env steps are done.

    Returns
    -------
    dict
        ``steps`` (done, a multiple of ``num_envs``), ``nonfinite_obs``,
        ``nonfinite_rewards`` (counts of env steps), ``diverged``, ``episodes``,
        ``rss_start_mb`` (after 100 warm-up steps), ``rss_end_mb``,
        ``rss_growth_mb``, ``wall_s``, ``steps_per_s``.
    """
    import gymnasium as gym

    import furuta_gym  # noqa: F401  (registers the envs)

    if steps < 1 or num_envs < 1:
        raise ValueError(f"steps and num_envs must be positive, got {steps}, {num_envs}")
    envs = gym.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point", **SOAK_OPTIONS)
    rng = np.random.default_rng(seed)
    envs.reset(seed=seed)
    iterations = max(1, -(-steps // num_envs))
    half = num_envs // 2
    counts = {"nonfinite_obs": 0, "nonfinite_rewards": 0, "diverged": 0, "episodes": 0}
    actions = np.empty((num_envs, 1), dtype=np.float32)
    warmup = min(100, iterations)
    rss_start = None
    start = time.perf_counter()
    report_every = max(1, iterations // 10)
    for k in range(iterations):
        actions[:half, 0] = rng.choice(np.array([-1.0, 1.0], dtype=np.float32), half)
        actions[half:, 0] = rng.uniform(-1.0, 1.0, num_envs - half)
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        counts["nonfinite_obs"] += int(np.count_nonzero(~np.isfinite(obs).all(axis=1)))
        counts["nonfinite_rewards"] += int(np.count_nonzero(~np.isfinite(rewards)))
        counts["diverged"] += int(np.count_nonzero(infos.get("diverged", False)))
        counts["episodes"] += int(np.count_nonzero(terminated | truncated))
        if k + 1 == warmup:
            rss_start = rss_mb()
        if progress is not None and (k + 1) % report_every == 0:
            progress(f"soak: {(k + 1) * num_envs:,} of {iterations * num_envs:,} steps")
    wall = time.perf_counter() - start
    rss_end = rss_mb()
    envs.close()
    done = iterations * num_envs
    return {
        "env_id": env_id,
        "num_envs": num_envs,
        "options": SOAK_OPTIONS,
        "steps": done,
        **counts,
        "rss_start_mb": rss_start,
        "rss_end_mb": rss_end,
        "rss_growth_mb": None if rss_start is None or rss_end is None else rss_end - rss_start,
        "wall_s": wall,
        "steps_per_s": done / wall if wall > 0 else None,
    }
