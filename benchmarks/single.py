"""One environment through ``gymnasium.make``: Furuta against Gymnasium's CartPole-v1.

Every env runs the same loop, in the same process, interleaved: a step with
an action drawn beforehand from the env's action space (seeded), and a reset
whenever the episode ends, so resets are counted at the rate those actions
cause them (random torques topple the pendulum in about 0.5 s). The Furuta
step is ten RK4 substeps plus the whole sensor and command pipeline.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from gymnasium.vector.utils import batch_space

import furuta_gym  # noqa: F401  (registers the Furuta envs)
from benchmarks.timing import Stopwatch, interleaved

__all__ = ["CASES", "single_env_rates"]

#: name -> (env id, gymnasium.make options)
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "FurutaHold-v0": ("FurutaHold-v0", {}),
    "FurutaHold-v0 noisy": (
        "FurutaHold-v0",
        {"angle_noise_std": 1e-3, "torque_noise_std": 2e-3, "measurement_delay": 1},
    ),
    "FurutaNav-v0": ("FurutaNav-v0", {}),
    "CartPole-v1": ("CartPole-v1", {}),
}


def _runner(
    env_id: str, options: dict[str, Any], steps: int, seed: int
) -> Callable[[], tuple[float, float]]:
    env = gym.make(env_id, **options)
    batch = batch_space(env.action_space, steps)  # one sample() call for all the steps
    batch.seed(seed)
    actions = list(batch.sample())  # what env.action_space.sample() gives, step by step
    env.reset(seed=seed)
    env.step(actions[0])  # past the passive checker's first-step checks

    def run() -> tuple[float, float]:
        env.reset(seed=seed)
        step, reset = env.step, env.reset
        with Stopwatch() as clock:
            for a in actions:
                _, _, terminated, truncated, _ = step(a)
                if terminated or truncated:
                    reset()
        return clock.seconds

    return run


def single_env_rates(
    steps: int = 20_000, repeat: int = 3, seed: int = 0, cases: list[str] | None = None
) -> dict[str, dict[str, Any]]:
    """Steps/s of each of :data:`CASES` (or of ``cases``), best and median of ``repeat``.

    Returns ``{case: {"env_id", "options", "steps", "per_s", "median_per_s", "repeats"}}``.
    """
    names = list(CASES) if cases is None else cases
    runs = {name: _runner(*CASES[name], steps, seed) for name in names}
    rates = interleaved(runs, repeat, {name: steps for name in names})
    return {
        name: {"env_id": CASES[name][0], "options": CASES[name][1], "steps": steps, **rates[name]}
        for name in names
    }
