"""The native vector env at several N, its kernel alone, and the bare RK4.

:func:`vector_rates` builds each env with
``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``
(NEXT_STEP autoreset, the registered time limits) and times ``envs.step``
only, under two policies whose actions are computed (untimed) with numpy:

* ``"hinf"``: the paper's controller (16),
  :class:`baselines.controllers.HInfObserverController`, batched. It holds
  the pendulums up, so episodes end at the time limit: resets at a realistic
  rate.
* ``"zero"``: no torque. Every pendulum falls within about 0.6 s and is reset:
  the worst case for resets (one env in 60 resets at every step).

Each repeat continues the same episodes (a short warm-up first spreads the
falls of the ``"zero"`` policy over time). :func:`vector_rates` also times the
batch's compiled step alone (``FurutaBatch.step``, no Python around it) and
:func:`benchmarks.kernels.bare_rk4`, interleaved with the envs at the same N:
the env's rate over the bare RK4's is the share of a step spent integrating.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

import furuta_gym  # noqa: F401  (registers the Furuta envs)
from benchmarks.kernels import bare_rk4
from benchmarks.timing import Stopwatch, interleaved
from furuta_gym.batch import FurutaBatch
from furuta_gym.config import FurutaConfig
from furuta_gym.tasks import Task

__all__ = ["POLICIES", "steps_for", "vector_rates"]

POLICIES = ("hinf", "zero")


def steps_for(num_envs: int, budget: int, low: int = 20, high: int = 3000) -> int:
    """Control steps per repeat so that one repeat is about ``budget`` env-steps."""
    return int(min(high, max(low, budget // num_envs)))


def _policy(name: str, envs: Any) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    n = envs.num_envs
    if name == "zero":
        zeros = np.zeros((n, 1), dtype=np.float32)
        return lambda obs, starts: zeros
    if name == "hinf":
        from baselines.controllers import HInfObserverController

        controller = HInfObserverController.for_env(envs.unwrapped)
        return lambda obs, starts: controller.predict(obs, episode_start=starts)[0]
    raise ValueError(f"unknown policy {name!r}; valid: {', '.join(POLICIES)}")


def _env_runner(env_id: str, num_envs: int, policy: str, steps: int, seed: int):
    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point")
    act = _policy(policy, envs)
    obs, _ = envs.reset(seed=seed)
    state = {"obs": obs, "starts": np.ones(num_envs, dtype=bool), "done": np.zeros(num_envs, bool)}

    def advance(count: int) -> tuple[float, float]:
        obs, starts, done = state["obs"], state["starts"], state["done"]
        clock = Stopwatch()
        for _ in range(count):
            action = act(obs, starts)
            with clock:
                obs, _, terminated, truncated, _ = envs.step(action)
            # NEXT_STEP autoreset: the envs that ended last step were reset by this one.
            starts, done = done, terminated | truncated
        state.update(obs=obs, starts=starts, done=done)
        return clock.seconds

    advance(min(steps, 100))  # warm-up: spreads the falls of the zero policy
    return envs, lambda: advance(steps)


#: Steps after which the kernel and bare-RK4 runs go back to their initial states (untimed).
RESTART_EVERY = 20


def _kernel_runners(num_envs: int, steps: int, task: Task, seed: int):
    """Timed callables of the compiled step alone and of the bare RK4, at ``num_envs``.

    Both start from the envs' initial tilts, with no torque, and go back to
    them every :data:`RESTART_EVERY` steps (0.2 s, outside the timing): the
    pendulums stay within about 0.1 rad of upright, as under a balancing
    policy. (Left to fall, they would swing through large angles, where the C
    library's sin and cos take a slower path: a fallen pendulum costs about
    20 % more to integrate.)
    """
    config = FurutaConfig(task=task)
    batch = FurutaBatch(config, num_envs)
    rngs = [np.random.default_rng(seed + i) for i in range(num_envs)]
    batch.reset_envs(np.arange(num_envs), rngs)
    snapshot = [a.copy() for a in (batch.x, batch.fs, batch.ist, batch.ring)]
    action = np.zeros(num_envs)
    coef, x0 = batch.coef.copy(), batch.x.copy()
    x = x0.copy()
    torque = np.zeros(num_envs)
    h, substeps = config.dt / config.substeps, config.substeps
    batch.step(action)
    bare_rk4(coef, x, torque, h, substeps)
    chunks = [RESTART_EVERY] * (steps // RESTART_EVERY) + [steps % RESTART_EVERY]

    def kernel() -> tuple[float, float]:
        clock = Stopwatch()
        for chunk in chunks:
            for saved, live in zip(
                snapshot, (batch.x, batch.fs, batch.ist, batch.ring), strict=True
            ):
                live[...] = saved
            with clock:
                for _ in range(chunk):
                    batch.step(action)
        return clock.seconds

    def bare() -> tuple[float, float]:
        clock = Stopwatch()
        for chunk in chunks:
            x[...] = x0
            with clock:
                for _ in range(chunk):
                    bare_rk4(coef, x, torque, h, substeps)
        return clock.seconds

    return kernel, bare


def vector_rates(
    num_envs: int,
    env_ids: tuple[str, ...] = ("FurutaHold-v0", "FurutaNav-v0"),
    policies: tuple[str, ...] = POLICIES,
    budget: int = 200_000,
    repeat: int = 3,
    seed: int = 0,
) -> dict[str, Any]:
    """Env-steps/s at ``num_envs`` of ``envs.step`` for each env id and policy, of the
    kernel alone (FurutaHold-v0's configuration) and of the bare RK4, all interleaved.

    ``budget`` is the number of env-steps per repeat (steps = budget / N,
    within [20, 3000]). Returns ``{"num_envs", "steps", "envs": [{"env_id",
    "policy", **summary}, ...], "kernel": summary, "bare_rk4": summary,
    "substeps"}`` with :func:`benchmarks.timing.summary`'s rates.
    """
    steps = steps_for(num_envs, budget)
    runs: dict[str | tuple[str, str], Callable[[], tuple[float, float]]] = {}
    closers = []
    for env_id in env_ids:
        for policy in policies:
            envs, run = _env_runner(env_id, num_envs, policy, steps, seed)
            runs[(env_id, policy)] = run
            closers.append(envs)
    runs["kernel"], runs["bare_rk4"] = _kernel_runners(num_envs, steps, "hold", seed)
    rates = interleaved(runs, repeat, dict.fromkeys(runs, steps * num_envs))
    for envs in closers:
        envs.close()
    return {
        "num_envs": num_envs,
        "steps": steps,
        "envs": [
            {"env_id": env_id, "policy": policy, **rates[(env_id, policy)]}
            for env_id in env_ids
            for policy in policies
        ],
        "kernel": rates["kernel"],
        "bare_rk4": rates["bare_rk4"],
        "substeps": FurutaConfig().substeps,
    }
