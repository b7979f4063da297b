"""A Stable-Baselines3 VecEnv over the native batched Furuta simulator.

:class:`FurutaSB3VecEnv` wraps :class:`furuta_gym.vector.FurutaVectorEnv` in
SAME_STEP autoreset mode and speaks SB3's VecEnv API: ``step`` returns
``(obs, rewards, dones, infos)`` with one info dict per environment; an
environment that ends is reset at once, its last observation stored in
``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` set when
the time limit (and not a fall) ended it, exactly as SB3's DummyVecEnv does
for single environments under a TimeLimit. The info dicts of finished
environments describe their last step, not the reset.

Like SB3's VecMonitor (and the Monitor that ``make_vec_env`` puts around each
env of a DummyVecEnv), the info of an environment whose episode ends carries
``info["episode"] = {"r": return, "l": length, "t": seconds since the VecEnv
was made}``, so SB3 logs ``rollout/ep_rew_mean`` and ``rollout/ep_len_mean``.

All N plants are stepped in one compiled call, so collecting experience costs
little more than integrating the plant.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

import furuta_gym
from furuta_gym.batch import INFO_KEYS
from furuta_gym.vector import FurutaVectorEnv

__all__ = ["INFO_KEYS", "FurutaSB3VecEnv"]


class FurutaSB3VecEnv(VecEnv):
    """``n_envs`` Furuta environments as one SB3 VecEnv.

    Parameters
    ----------
    env_id : str
        A registered Furuta id (FurutaHold-v0, FurutaNav-v0); its registered
        kwargs and ``max_episode_steps`` apply.
    n_envs : int
        Number of environments.
    env_kwargs : dict, optional
        Options of :class:`furuta_gym.config.FurutaConfig`, overriding the
        registered ones (and ``max_episode_steps``, as gymnasium.make takes it).
    max_episode_steps : int, optional
        Overrides the registered time limit.
    seed : int, optional
        Seeds the next reset (environment i gets seed + i, like SB3's
        ``make_vec_env``).
    info_keys : sequence of str
        Which of :data:`INFO_KEYS` go into every info dict (fewer is faster).
    """

    def __init__(
        self,
        env_id: str = "FurutaHold-v0",
        n_envs: int = 1,
        *,
        env_kwargs: dict[str, Any] | None = None,
        max_episode_steps: int | None = None,
        seed: int | None = None,
        info_keys: Sequence[str] = INFO_KEYS,
    ) -> None:
        if env_id not in furuta_gym.ENV_IDS:
            raise ValueError(f"unknown env id {env_id!r}; valid: {', '.join(furuta_gym.ENV_IDS)}")
        unknown = sorted(set(info_keys) - set(INFO_KEYS))
        if unknown:
            raise ValueError(f"unknown info_keys {unknown}; valid: {list(INFO_KEYS)}")
        spec = gym.spec(env_id)
        kwargs = {**spec.kwargs, **(env_kwargs or {})}
        # As with gymnasium.make, env_kwargs may carry the time limit.
        steps = kwargs.pop("max_episode_steps", spec.max_episode_steps)
        steps = steps if max_episode_steps is None else max_episode_steps
        self.env_id = env_id
        self.venv = FurutaVectorEnv(
            n_envs, max_episode_steps=steps, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs
        )
        self.info_keys = tuple(info_keys)
        #: keys of :data:`INFO_KEYS` also put into the info of an env whose episode ended
        #: (its last step's, beside ``terminal_observation``): what
        #: :class:`agents.privileged.PrivilegedVecEnv` needs of the last state
        self.final_info_keys: tuple[str, ...] = ()
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.spec = spec
        if seed is not None:
            self.seed(seed)
        self._actions = np.zeros((n_envs, 1), dtype=np.float32)
        # Episode statistics, as VecMonitor keeps them.
        self._t_start = time.time()
        self._episode_returns = np.zeros(n_envs, dtype=np.float64)
        self._episode_lengths = np.zeros(n_envs, dtype=np.int64)

    @property
    def config(self) -> furuta_gym.FurutaConfig:
        """The environments' configuration (shared by all)."""
        return self.venv.config

    # ------------------------------------------------------------------ VecEnv
    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        if seeds is not None and any(s is None for s in seeds):
            raise ValueError("seed either all environments or none")
        obs, _ = self.venv.reset(seed=seeds)
        self._episode_returns[:] = 0.0
        self._episode_lengths[:] = 0
        self.reset_infos = self._info_list()
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        a = np.asarray(actions)
        self._actions = a.reshape(self.num_envs, 1) if a.size == self.num_envs else a

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """VecEnv.step (``step_async`` then ``step_wait``), typed: one observation array."""
        self.step_async(actions)
        return self.step_wait()

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, final = self.venv.advance(self._actions)
        dones = terminated | truncated
        self._episode_returns += rewards  # in float64, as Monitor sums them
        self._episode_lengths += 1
        rewards = rewards.astype(np.float32)
        late = (truncated & ~terminated).tolist()
        if self.info_keys:
            infos = self._info_list()
            for info, by_time in zip(infos, late, strict=True):
                info["TimeLimit.truncated"] = by_time
        else:  # the common case in training: no dicts to fill from the batch
            infos = [{"TimeLimit.truncated": by_time} for by_time in late]
        if final is not None:
            for i, last_obs, last_info in zip(*final, strict=True):
                info = self._select(last_info)
                for key in self.final_info_keys:
                    info[key] = last_info[key]
                info["terminal_observation"] = last_obs
                info["TimeLimit.truncated"] = late[i]
                infos[i] = info
        if dones.any():
            self._episode_statistics(np.flatnonzero(dones), infos)
        return obs, rewards, dones, infos

    def _episode_statistics(self, ended: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """``info["episode"]`` of the environments whose episode just ended (VecMonitor's)."""
        elapsed = round(time.time() - self._t_start, 6)
        for i in ended.tolist():
            infos[i]["episode"] = {
                "r": round(float(self._episode_returns[i]), 6),
                "l": int(self._episode_lengths[i]),
                "t": elapsed,
            }
        self._episode_returns[ended] = 0.0
        self._episode_lengths[ended] = 0

    def _info_list(self) -> list[dict[str, Any]]:
        if not self.info_keys:
            return [{} for _ in range(self.num_envs)]
        infos = self.venv.batch.infos()
        if len(self.info_keys) < len(INFO_KEYS):
            infos = [self._select(info) for info in infos]
        return infos

    def _select(self, info: dict[str, Any]) -> dict[str, Any]:
        return {key: info[key] for key in self.info_keys}

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attributes shared by all the environments (render_mode, config, spec, ...)."""
        value: Any
        if attr_name == "render_mode":
            value = self.venv.render_mode
        elif attr_name == "spec":
            value = gym.spec(self.env_id)
        else:
            value = getattr(self.venv, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if indices is not None and self._indices(indices) != list(range(self.num_envs)):
            raise ValueError("the environments share one batch: set attributes for all of them")
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        """Call a method of the vector env (it acts on all environments) once."""
        if indices is not None and self._indices(indices) != list(range(self.num_envs)):
            raise ValueError("the environments share one batch: call methods on all of them")
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result] * self.num_envs

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
