"""Residual reinforcement learning on top of a classical controller.

With ``--residual hinf`` the environment the agent trains in applies::

    a_env = clip(a_policy + a_hinf(obs), -1, 1)

where ``a_hinf`` is the paper's observer-based H∞ controller (16)
(:class:`baselines.controllers.HInfObserverController`) on the raw
observation; ``--residual lqr`` adds :class:`baselines.controllers.LQRController`
instead, and ``--residual swingup`` (FurutaSwingUp-v0) the energy-pumping swing-up
controller with its hinf-pole catch (:class:`baselines.swingup.SwingUpController`), so the
agent starts from a policy that swings up on the nominal plant and learns what the
nominal model gets wrong. ``swingup-v1`` (:class:`baselines.swingup.SwingUpV1Controller`,
issue 16's swing-up with its LQR catch) is the base the shipped ``ppo-residual-swingup``
was trained on; its metadata names it. :class:`ResidualVecEnv` does this as an SB3
VecEnvWrapper (under
VecNormalize, so the controller sees unnormalized observations); it passes the
done flags as ``episode_start`` so the controller's compensator memory restarts
with every episode, exactly as at evaluation, where
:class:`agents.policy.LoadedPolicy` adds the same controller's action.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from furuta_gym.policy import Policy

if TYPE_CHECKING:
    from gymnasium import spaces

    from baselines.controllers import Controller

__all__ = ["RESIDUALS", "SWINGUP_RESIDUALS", "ResidualVecEnv", "make_residual"]

#: name -> description of the base controllers a residual policy can learn on
RESIDUALS = {
    "hinf": "the paper's observer-based H∞ controller (16)",
    "lqr": "LQR on the reduced model (10), on the velocity estimates",
    "swingup": "the energy-pumping swing-up controller with its hinf-pole catch (FurutaSwingUp-v0)",
    "swingup-v1": "issue 16's swing-up controller with its LQR catch, the base of the shipped "
    "ppo-residual-swingup (FurutaSwingUp-v0)",
}

#: the residual bases of FurutaSwingUp-v0 (the others are of the holding envs)
SWINGUP_RESIDUALS = ("swingup", "swingup-v1")


def make_residual(name: str, *, dt: float, torque_limit: float) -> Controller:
    """The base controller called ``name``, for a control period ``dt`` (s) and torque limit (N·m).

    Raises
    ------
    ValueError
        For an unknown name.
    """
    if name == "hinf":
        from baselines.controllers import HInfObserverController

        return HInfObserverController(dt=dt, torque_limit=torque_limit)
    if name == "lqr":
        from baselines.controllers import LQRController

        return LQRController(dt=dt, torque_limit=torque_limit)
    if name == "swingup":
        from baselines.swingup import SwingUpController

        return SwingUpController(dt=dt, torque_limit=torque_limit)
    if name == "swingup-v1":
        from baselines.swingup import SwingUpV1Controller

        return SwingUpV1Controller(dt=dt, torque_limit=torque_limit)
    raise ValueError(f"unknown residual base {name!r}; valid: {', '.join(RESIDUALS)}")


class ResidualVecEnv(VecEnvWrapper):
    """Adds a controller's action to the agent's, then clips to the action space.

    Parameters
    ----------
    venv : VecEnv
        Furuta environments (raw observations).
    controller : object
        Has ``predict(obs, episode_start=...) -> (action, None)`` and
        ``reset()`` (a :mod:`baselines.controllers` controller).
    raw_observations : callable, optional
        Returns the envs' raw observations (N, 5) now, for envs whose
        observation is the agent's (``mask_theta1``, ``history``): the
        controller reads the raw sensors, as at evaluation. Default: the
        observations the envs return.
    """

    action_space: spaces.Box  # (the Furuta envs' torque box; for the type checker)

    def __init__(self, venv: VecEnv, controller: Policy, raw_observations: Any = None) -> None:
        super().__init__(venv)
        self.controller = controller
        self._raw = raw_observations
        self._obs: np.ndarray | None = None
        self._starts = np.ones(self.num_envs, dtype=bool)
        self._low = np.asarray(self.action_space.low, dtype=np.float32)
        self._high = np.asarray(self.action_space.high, dtype=np.float32)

    def reset(self) -> np.ndarray:
        obs = cast(np.ndarray, self.venv.reset())  # a Box observation space: one array
        self.controller.reset()
        self._obs = obs if self._raw is None else self._raw()
        self._starts = np.ones(self.num_envs, dtype=bool)
        return obs

    def base_action(self) -> np.ndarray:
        """The controller's action on the current observations (advances its memory)."""
        if self._obs is None:
            raise RuntimeError("reset the environment before stepping it")
        action, _ = self.controller.predict(self._obs, episode_start=self._starts)
        self._starts = np.zeros(self.num_envs, dtype=bool)
        return action

    def step_async(self, actions: np.ndarray) -> None:
        policy = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        total = np.clip(policy + self.base_action(), self._low, self._high)
        self.venv.step_async(total)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs if self._raw is None else self._raw()
        self._starts = np.asarray(dones, dtype=bool).copy()
        return obs, rewards, dones, infos
