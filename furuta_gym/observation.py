"""What a learned agent observes: θ1 masking, a history of observations and actions, and a
low-passed command.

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

Filtered command
----------------
With ``command_filter = τ_c > 0`` (s) one entry is appended after all the others: the
command ``c`` (raw index 4) through the first-order low-pass ``1 / (τ_c s + 1)``,
discretized like the sensors' velocity filter (:mod:`furuta_gym.sensors`) at the control
period Δt::

    f_k = a f_{k-1} + (1 - a) c_k,    a = exp(-Δt / τ_c)

It tells the agent how long the present press has lasted (f → ±1 over a few τ_c), which
the 3-step history cannot. At a reset ``f`` starts at the first observation's command (the
filter at rest, as the history slots start at the first observation). ``command_filter =
0`` (the default) is off: the observation is the one above, bit for bit, and the option is
left out of :func:`observation_options` (so the metadata of runs without it is unchanged).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, TypedDict

import numpy as np
from gymnasium import spaces

from furuta_gym.safeio import short

__all__ = [
    "COMMAND_INDEX",
    "OBSERVATION_OPTIONS",
    "OBS_SIZE",
    "AgentObservation",
    "ObservationOptions",
    "observation_options",
]

OBS_SIZE = 5  # the raw observation [θ1, θ2, θ̇1, θ̇2, command]
#: The env options that change what an agent observes (not what the sensors measure).
OBSERVATION_OPTIONS = ("mask_theta1", "history", "command_filter")
#: longest history (steps) an agent may observe: 6000 floats per env at most
MAX_HISTORY = 1000
#: index of the command in every raw observation
COMMAND_INDEX = 4
#: longest command-filter time constant, s (one hour: longer is a constant)
MAX_COMMAND_FILTER = 3600.0


class _RequiredOptions(TypedDict):
    mask_theta1: bool
    history: int


class ObservationOptions(_RequiredOptions, total=False):
    """The observation options (a plain dict): :class:`AgentObservation`'s keyword arguments.

    ``command_filter`` (τ_c, s) is present only when on (> 0).
    """

    command_filter: float


def check_command_filter(value: Any) -> float:
    """``command_filter`` as a float τ_c in [0, :data:`MAX_COMMAND_FILTER`] s; ValueError if not."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"command_filter must be a time constant in s (>= 0), got {short(value)}")
    tau = float(value)
    if not math.isfinite(tau) or tau < 0.0 or tau > MAX_COMMAND_FILTER:
        raise ValueError(
            f"command_filter must be a time constant in [0, {MAX_COMMAND_FILTER:g}] s, "
            f"got {short(value)}"
        )
    return tau


def observation_options(options: Mapping[str, Any] | None) -> ObservationOptions:
    """The observation options (:data:`OBSERVATION_OPTIONS`) in ``options``, defaults filled.

    ``command_filter`` is included only when on (> 0), so the options of an observation
    without it are those recorded before it existed.
    """
    options = options or {}
    opts: ObservationOptions = {
        "mask_theta1": bool(options.get("mask_theta1", False)),
        "history": int(options.get("history", 0)),
    }
    tau = check_command_filter(options.get("command_filter", 0.0))
    if tau > 0.0:
        opts["command_filter"] = tau
    return opts


class AgentObservation:
    """The agent's observation of ``num_envs`` envs, built from their raw observations.

    Parameters
    ----------
    num_envs : int
    mask_theta1 : bool
        Replace θ1 (index 0 of every raw observation) by 0.
    history : int
        Observations and actions kept (see the module docstring); 0: none.
    command_filter : float
        Time constant τ_c of the filtered command appended last, s (module docstring);
        0: none.
    dt : float, optional
        The control period Δt, s; required when ``command_filter`` > 0.
    raw_size : int
        Entries of a raw observation (5; 7 for FurutaSwingUp-v0).
    """

    def __init__(
        self,
        num_envs: int,
        mask_theta1: bool = False,
        history: int = 0,
        command_filter: float = 0.0,
        *,
        dt: float | None = None,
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
        self.command_filter = check_command_filter(command_filter)
        #: the filter's discrete pole exp(-Δt/τ_c) (None: no filtered command)
        self.command_pole: float | None = None
        if self.command_filter > 0.0:
            if dt is None or not math.isfinite(dt) or dt <= 0.0:
                raise ValueError(
                    f"a command_filter needs the control period dt > 0 s, got {short(dt)}"
                )
            self.command_pole = math.exp(-float(dt) / self.command_filter)
        k = max(self.history, 1)
        self._n_obs = self.raw_size * k  # observation slots
        self._filtered = self.command_pole is not None
        self.size = self._n_obs + self.history + int(self._filtered)
        # the filter's state in float64 (the observation holds its float32 copy)
        self._command = np.zeros(self.num_envs)
        #: the agent's observations, (num_envs, size) float32
        self.obs = np.zeros((self.num_envs, self.size), dtype=np.float32)

    @property
    def identity(self) -> bool:
        """Whether the agent sees the raw observation unchanged."""
        return not self.mask_theta1 and self.history == 0 and not self._filtered

    def space(self, raw: spaces.Box) -> spaces.Box:
        """The observation space, from the raw one (bounds repeated; actions in [-1, 1];
        the filtered command within the command's bounds)."""
        low, high = raw.low.astype(np.float32), raw.high.astype(np.float32)
        k = max(self.history, 1)
        cmd = slice(COMMAND_INDEX, COMMAND_INDEX + int(self._filtered))  # empty when off
        c_low, c_high = low[cmd], high[cmd]
        low = np.concatenate([np.tile(low, k), -np.ones(self.history, dtype=np.float32), c_low])
        high = np.concatenate([np.tile(high, k), np.ones(self.history, dtype=np.float32), c_high])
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
        if self._filtered:
            command = np.asarray(raw, dtype=np.float64).reshape(-1, self.raw_size)[:, COMMAND_INDEX]
            self._command[index] = command
            self.obs[index, -1] = self._command[index]

    def push(self, raw: np.ndarray, actions: np.ndarray) -> None:
        """One step of every env: the new raw observations (num_envs, 5) after ``actions``
        (num_envs,) or (num_envs, 1), normalized torques (clipped to [-1, 1] here)."""
        o = self._masked(raw)
        n, obs, size = self._n_obs, self.obs, self.raw_size
        if self.history > 1:
            obs[:, size:n] = obs[:, : n - size].copy()
            h = self.history
            obs[:, n + 1 : n + h] = obs[:, n : n + h - 1].copy()
        obs[:, :size] = o
        if self.history:
            a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs)
            obs[:, n] = np.clip(a, -1.0, 1.0)
        if self.command_pole is not None:
            pole = self.command_pole
            command = np.asarray(raw, dtype=np.float64).reshape(self.num_envs, size)
            self._command = pole * self._command + (1.0 - pole) * command[:, COMMAND_INDEX]
            obs[:, -1] = self._command
