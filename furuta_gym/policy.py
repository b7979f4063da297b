"""The one interface every controller and agent of the project has: :class:`Policy`.

It is Stable-Baselines3's ``predict`` plus a ``reset``, on the envs' observations.
The baselines' controllers (:class:`baselines.controllers.Controller` and the
swing-up controller), the loaded agents (:class:`agents.policy.LoadedPolicy`),
the residual RL bases (:func:`agents.residual.make_residual`) and the policies
the evaluation jobs play (:meth:`experiments.run.rollout.PolicySource.for_env`)
satisfy it. It lives here, in the lowest package, so that every package may
name it; this module imports nothing of the project.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy"]


@runtime_checkable
class Policy(Protocol):
    """What plays an episode: SB3-style ``predict``, and ``reset`` between episodes.

    ``isinstance(obj, Policy)`` checks that both methods exist (not their signatures).
    """

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Normalized torque actions for one observation or a batch.

        Parameters
        ----------
        observation : numpy.ndarray
            One observation, shape (n_obs,), or a batch, shape (N, n_obs): the env's
            observation (n_obs = 5 for FurutaHold-v0 and FurutaNav-v0,
            ``[θ1, θ2, θ̇1, θ̇2, c]`` in rad, rad/s and the command; 7 for
            FurutaSwingUp-v0, which appends sin θ2 and cos θ2).
        state : object, optional
            A recurrent policy's memory (SB3's convention); memoryless policies pass it
            through, and ``None`` continues from the policy's own last state.
        episode_start : numpy.ndarray, optional
            Shape (N,) booleans: rows that start a new episode (their memory is cleared).
        deterministic : bool
            The mean action of a stochastic policy (the baselines are deterministic).

        Returns
        -------
        action : numpy.ndarray
            Shape (1,) for one observation or (N, 1) for a batch, float32: the motor
            torque as a fraction of the env's ``torque_limit``, in [-1, 1].
        state : object
            The policy's memory after this call (``None`` or ``state`` when memoryless).
        """
        ...

    def reset(self) -> None:
        """Forget every memory (observer states, histories, LSTM states): a new episode."""
        ...
