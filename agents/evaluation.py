"""Evaluate a policy on seeded episodes with the project's metrics.

:func:`evaluate` runs ``n_episodes`` episodes at once in the batched env
(episode i with seed ``seed + i``), one per row, and returns the metrics of
:mod:`furuta_gym.metrics` for each, plus the return and the length. Training
uses it for its periodic evaluation; anything with the baselines'
``predict``/``reset`` interface can be evaluated.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.vec_env import FurutaSB3VecEnv
from furuta_gym.metrics import METRICS, TraceRecorder, episode_metrics
from furuta_gym.policy import Policy

__all__ = ["TRACE_KEYS", "evaluate", "summarize"]

#: The info keys :class:`furuta_gym.metrics.TraceRecorder` reads.
TRACE_KEYS = ("state", "command", "target", "torque", "w")


def evaluate(
    policy: Policy,
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
    *,
    n_episodes: int = 10,
    seed: int = 0,
    deterministic: bool = True,
) -> list[dict[str, float]]:
    """Run ``n_episodes`` seeded episodes with ``policy``; one metrics dict per episode.

    Parameters
    ----------
    policy : object
        ``predict(obs (N, 5), state=..., episode_start=...) -> (actions (N, 1), state)``
        and ``reset()``; the returned state is passed back in (recurrent policies).
    env_id, env_kwargs
        The environment (registered id and options).
    n_episodes : int
        Episodes, run side by side; episode i uses seed ``seed + i``.
    seed : int
        First episode seed.
    deterministic : bool
        Passed to ``predict``.

    Returns
    -------
    list of dict
        Every metric of :data:`furuta_gym.metrics.METRICS`, plus ``return``
        (sum of rewards) and ``length`` (steps).
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    env = FurutaSB3VecEnv(
        env_id, n_episodes, env_kwargs=env_kwargs, seed=seed, info_keys=TRACE_KEYS
    )
    try:
        horizon = env.venv.max_episode_steps or 0
        recorders = [
            TraceRecorder(dt=env.config.dt, torque_limit=env.config.torque_limit, horizon=horizon)
            for _ in range(n_episodes)
        ]
        returns = np.zeros(n_episodes)
        results: list[dict[str, float] | None] = [None] * n_episodes
        obs = env.reset()
        policy.reset()
        starts = np.ones(n_episodes, dtype=bool)
        state = None  # a recurrent policy's memory, passed back in (SB3's convention)
        while any(r is None for r in results):
            action, state = policy.predict(
                obs, state=state, episode_start=starts, deterministic=deterministic
            )
            obs, rewards, dones, infos = env.step(action)
            starts = np.asarray(dones, dtype=bool)  # a finished row restarts (auto-reset)
            for i in range(n_episodes):
                if results[i] is not None:
                    continue
                recorders[i].record(infos[i])
                returns[i] += float(rewards[i])
                if dones[i]:
                    terminated = not infos[i]["TimeLimit.truncated"]
                    metrics = episode_metrics(recorders[i].trace(terminated))
                    results[i] = {**metrics, "return": returns[i], "length": len(recorders[i])}
    finally:
        env.close()
    return [r for r in results if r is not None]  # (all of them: the loop ran until then)


def summarize(episodes: list[dict[str, float]]) -> dict[str, float]:
    """Mean of every metric over episodes (NaN-valued metrics ignored; NaN if all are)."""
    out: dict[str, float] = {}
    for name in ("return", "length", *METRICS):
        values = [e[name] for e in episodes if not math.isnan(e[name])]
        out[name] = float(np.mean(values)) if values else math.nan
    out["falls"] = float(sum(e["fell"] for e in episodes))
    out["episodes"] = float(len(episodes))
    return out
