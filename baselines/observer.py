"""The disturbance observer of section 5.3, equation (17).

From the linear model (10), ``B1 ω = ẋ - A x - B2 u`` with ``x = [θ̇1, θ2, θ̇2]``
and ``ω = [w, ẇ]``. Reading the three rows separately gives (17)::

    ŵ1 = (ẋ1 - A11 x1 - A12 x2 - B2_1 u) / B1_11     (w seen through the disk row)
    ŵ  =  ẋ2 - x3                                   (ẇ seen through the kinematic row)
    ŵ3 = (ẋ3 - A31 x1 - A32 x2 - B2_3 u) / B1_31     (w seen through the pendulum row)

The paper finds ŵ1 ≈ ŵ3 (fig. 12) and ŵ ≈ 0 (fig. 13): the navigation comes
from a perturbation that acts like a torque on the pendulum.

Implementation, at the control period Δt, from what the controller has
(the observation and the torque it applied):

* x1, x3: the environment's velocity estimates (obs[2], obs[3]); x2: the
  encoder's θ2 (obs[1]);
* ẋ1, ẋ3: backward differences of the velocity estimates; ẋ2: the backward
  difference of the raw θ2 reading (so ŵ compares two different velocity
  estimates, not one with itself);
* u: the motor torque of the step that produced the observation, so it is
  aligned with the differences;
* each raw estimate is passed through a first-order low-pass of cutoff
  ``cutoff`` rad/s (discretized exactly), because twice-differenced encoder
  counts are noisy (one count over Δt² is 3.9 rad/s² at 100 Hz).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from baselines._checks import as_matrix

__all__ = ["DisturbanceObserver"]


class DisturbanceObserver:
    """Equation (17) on Furuta observations, for one env or a batch.

    Parameters
    ----------
    A, B1, B2 : array_like, optional
        The design model (10); default the published matrices of section 5.2.
    dt : float
        Control period, s.
    cutoff : float
        Low-pass cutoff of the estimates, rad/s.

    Attributes
    ----------
    w1, w_rate, w3 : ndarray (N,)
        The latest ŵ1 (rad), ŵ (rad/s) and ŵ3 (rad).
    """

    def __init__(
        self,
        A: Any = None,
        B1: Any = None,
        B2: Any = None,
        *,
        dt: float = 0.01,
        cutoff: float = 5.0,
    ) -> None:
        from furuta_gym.linear import PUBLISHED_A, PUBLISHED_B1, PUBLISHED_B2

        self.A = as_matrix(PUBLISHED_A if A is None else A, "A", (3, 3))
        self.B1 = as_matrix(PUBLISHED_B1 if B1 is None else B1, "B1", (3, 2))
        self.B2 = as_matrix(PUBLISHED_B2 if B2 is None else B2, "B2", (3, 1))
        if self.B1[0, 0] == 0.0 or self.B1[2, 0] == 0.0:
            raise ValueError("B1[0, 0] and B1[2, 0] must be nonzero: (17) divides by them")
        for label, value in (("dt", dt), ("cutoff", cutoff)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{label} must be a positive number, got {value!r}")
        self.dt = float(dt)
        self.cutoff = float(cutoff)
        self._alpha = math.exp(-cutoff * dt)
        self.reset()

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> DisturbanceObserver:
        """An observer at the control period of ``env``."""
        from baselines.controllers import control_settings

        return cls(dt=control_settings(env)[0], **kwargs)

    def reset(self) -> None:
        """Forget the history (start of new episodes)."""
        self._prev: np.ndarray | None = None
        self.w1 = self.w_rate = self.w3 = np.zeros(0)

    def update(
        self, observation: Any, torque: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | tuple[float, float, float]:
        """Process one step: the observation and the torque (N·m) that led to it.

        Returns (ŵ1, ŵ, ŵ3), each of shape (N,) (or floats for one observation).
        The first call only stores the observation and returns zeros.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        if obs.ndim != 2 or obs.shape[1] < 5:
            # (FurutaSwingUp-v0's 7 columns: the first 5 mean the same; the linear model (10)
            # behind the estimates holds near upright only.)
            raise ValueError(f"observation must have shape (5,) or (N, 5), got {obs.shape}")
        u = np.broadcast_to(np.asarray(torque, dtype=np.float64), (obs.shape[0],))
        if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(u))):
            raise ValueError("observation and torque must be finite")
        if self._prev is None or self._prev.shape != obs.shape:
            self._prev = obs.copy()
            self.w1 = np.zeros(obs.shape[0])
            self.w_rate = np.zeros(obs.shape[0])
            self.w3 = np.zeros(obs.shape[0])
        else:
            A, B1, B2, dt = self.A, self.B1, self.B2, self.dt
            x1, x2, x3 = obs[:, 2], obs[:, 1], obs[:, 3]
            dx1 = (obs[:, 2] - self._prev[:, 2]) / dt
            dx2 = (obs[:, 1] - self._prev[:, 1]) / dt
            dx3 = (obs[:, 3] - self._prev[:, 3]) / dt
            raw1 = (dx1 - A[0, 0] * x1 - A[0, 1] * x2 - B2[0, 0] * u) / B1[0, 0]
            raw_rate = dx2 - x3
            raw3 = (dx3 - A[2, 0] * x1 - A[2, 1] * x2 - B2[2, 0] * u) / B1[2, 0]
            a = self._alpha
            self.w1 = a * self.w1 + (1 - a) * raw1
            self.w_rate = a * self.w_rate + (1 - a) * raw_rate
            self.w3 = a * self.w3 + (1 - a) * raw3
            self._prev = obs.copy()
        if single:
            return float(self.w1[0]), float(self.w_rate[0]), float(self.w3[0])
        return self.w1.copy(), self.w_rate.copy(), self.w3.copy()
