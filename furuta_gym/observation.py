"""What a learned agent observes: θ1 masking and a history of observations and actions.

The one place of the observation transform. The environments apply it when
their options ``mask_theta1`` or ``history`` ask for it (training), and
:func:`agents.load_policy` applies the very same :class:`AgentObservation` to
the raw observations of an evaluation env (every controller, classical or
learned, gets the same raw observation; only what the network sees of it
differs), so training and evaluation agree bit for bit. Anything that
differentiates or re-implements a loaded policy must go through it too.

Layout
------
With ``history = k`` (k >= 1) the observation has ``6k`` entries::

    [o_t, o_{t-1}, ..., o_{t-k+1}, a_{t-1}, a_{t-2}, ..., a_{t-k}]

``o`` are raw observations ``[θ1, θ2, θ̇1, θ̇2, c]`` (rad, rad, rad/s, rad/s,
command; θ1 replaced by 0 with ``mask_theta1``), newest first, and ``a`` the
normalized torques the env applied (clipped to [-1, 1]), newest first. At a
reset the observation slots all hold the first observation and the action
slots 0. With ``history = 0`` the observation is ``o_t`` alone (5 entries).
FurutaSwingUp-v0's raw observations have 7 entries (sin θ2, cos θ2 appended), so
its history observation has ``8k``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, TypedDict

import numpy as np
from gymnasium import spaces

from furuta_gym.safeio import short

__all__ = [
    "OBSERVATION_OPTIONS",
    "OBS_SIZE",
    "AgentObservation",
    "ObservationOptions",
    "observation_options",
]

OBS_SIZE = 5  # the raw observation [θ1, θ2, θ̇1, θ̇2, command]
#: The env options that change what an agent observes (not what the sensors measure).
OBSERVATION_OPTIONS = ("mask_theta1", "history")
#: longest history (steps) an agent may observe: 6000 floats per env at most
MAX_HISTORY = 1000


class ObservationOptions(TypedDict):
    """The observation options (a plain dict): :class:`AgentObservation`'s keyword arguments."""

    mask_theta1: bool
    history: int


def observation_options(options: Mapping[str, Any] | None) -> ObservationOptions:
    """The observation options (:data:`OBSERVATION_OPTIONS`) in ``options``, defaults filled."""
    options = options or {}
    return {
        "mask_theta1": bool(options.get("mask_theta1", False)),
        "history": int(options.get("history", 0)),
    }


class AgentObservation:
    """The agent's observation of ``num_envs`` envs, built from their raw observations.

    Parameters
    ----------
    num_envs : int
    mask_theta1 : bool
        Replace θ1 (index 0 of every raw observation) by 0.
    history : int
        Observations and actions kept (see the module docstring); 0: none.
    """

    def __init__(
        self,
        num_envs: int,
        mask_theta1: bool = False,
        history: int = 0,
        *,
        raw_size: int = OBS_SIZE,
    ) -> None:
        if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or history < 0:
            raise ValueError(f"history must be a whole number >= 0, got {short(history)}")
        if history > MAX_HISTORY:
            raise ValueError(f"history must be at most {MAX_HISTORY} steps, got {history}")
        self.num_envs = int(num_envs)
        self.mask_theta1 = bool(mask_theta1)
        self.history = int(history)
        self.raw_size = int(raw_size)  # 5, or 7 for FurutaSwingUp-v0 (sin θ2, cos θ2 appended)
        k = max(self.history, 1)
        self._n_obs = self.raw_size * k  # observation slots
        self.size = self._n_obs + self.history
        #: the agent's observations, (num_envs, size) float32
        self.obs = np.zeros((self.num_envs, self.size), dtype=np.float32)

    @property
    def identity(self) -> bool:
        """Whether the agent sees the raw observation unchanged."""
        return not self.mask_theta1 and self.history == 0

    def space(self, raw: spaces.Box) -> spaces.Box:
        """The observation space, from the raw one (bounds repeated; actions in [-1, 1])."""
        low, high = raw.low.astype(np.float32), raw.high.astype(np.float32)
        k = max(self.history, 1)
        low = np.concatenate([np.tile(low, k), -np.ones(self.history, dtype=np.float32)])
        high = np.concatenate([np.tile(high, k), np.ones(self.history, dtype=np.float32)])
        return spaces.Box(low, high, dtype=np.float32)

    def _masked(self, raw: np.ndarray) -> np.ndarray:
        raw = np.asarray(raw, dtype=np.float32)
        if self.mask_theta1:
            raw = raw.copy()
            raw[..., 0] = 0.0
        return raw

    def reset(self, rows: Sequence[int] | np.ndarray | None, raw: np.ndarray) -> None:
        """Start the episodes of ``rows`` (None: all) from their raw observations ``raw``."""
        o = self._masked(raw)
        index = slice(None) if rows is None else np.asarray(rows, dtype=np.int64)
        k = max(self.history, 1)
        self.obs[index, : self._n_obs] = np.tile(o.reshape(-1, self.raw_size), (1, k))
        self.obs[index, self._n_obs :] = 0.0

    def push(self, raw: np.ndarray, actions: np.ndarray) -> None:
        """One step of every env: the new raw observations (num_envs, 5) after ``actions``
        (num_envs,) or (num_envs, 1), normalized torques (clipped to [-1, 1] here)."""
        o = self._masked(raw)
        n, obs, size = self._n_obs, self.obs, self.raw_size
        if self.history > 1:
            obs[:, size:n] = obs[:, : n - size].copy()
            obs[:, n + 1 :] = obs[:, n:-1].copy()
        obs[:, :size] = o
        if self.history:
            a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)
            obs[:, n] = np.clip(a, -1.0, 1.0)
