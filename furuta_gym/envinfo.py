"""What a Furuta environment is, whatever holds it: a single env, a wrapper, or a vector env.

Policies are built for an env (its control period and torque limit) and read its
observation; :func:`config_of` and :func:`single_spaces` answer for

* a :class:`~furuta_gym.envs.FurutaEnv`, bare or under Gymnasium wrappers
  (``gymnasium.make``);
* a :class:`~furuta_gym.vector.FurutaVectorEnv` (``gymnasium.make_vec`` with
  ``vectorization_mode="vector_entry_point"``), bare or under vector wrappers;
* a ``SyncVectorEnv`` or ``AsyncVectorEnv`` of Furuta envs (``make_vec`` with
  ``"sync"`` or ``"async"``), whose sub-environments must share one config;
* any object with a ``config`` attribute or a ``get_attr("config")`` method
  (Stable-Baselines3's VecEnvs).
"""

from __future__ import annotations

from typing import Any

from gymnasium import spaces

from furuta_gym.config import FurutaConfig

__all__ = ["config_of", "single_spaces"]


def config_of(env: Any) -> FurutaConfig:
    """The :class:`FurutaConfig` of a Furuta env, wrapper or vector env.

    Raises
    ------
    TypeError
        ``env`` is not a Furuta environment (no config to be found).
    ValueError
        The sub-environments of a vector env have different configs.
    """
    inner = getattr(env, "unwrapped", env)
    for holder in (env, inner):
        config = getattr(holder, "config", None)
        if isinstance(config, FurutaConfig):
            return config
    get_attr = getattr(inner, "get_attr", None) or getattr(env, "get_attr", None)
    if callable(get_attr):
        try:
            configs = list(get_attr("config"))
        except Exception:  # a sub-environment without it, in any process
            configs = []
        if configs and all(isinstance(c, FurutaConfig) for c in configs):
            if any(c != configs[0] for c in configs[1:]):
                raise ValueError(
                    f"the sub-environments of {env!r} have different configs; a policy is "
                    "built for one control period and torque limit"
                )
            return configs[0]
    raise TypeError(f"{env!r} is not a Furuta environment (it has no .config)")


def single_spaces(env: Any) -> tuple[spaces.Space, spaces.Space]:
    """(observation space, action space) of one sub-environment (or of the env itself)."""
    observation = getattr(env, "single_observation_space", None)
    action = getattr(env, "single_action_space", None)
    if observation is None or action is None:
        observation, action = env.observation_space, env.action_space
    return observation, action
