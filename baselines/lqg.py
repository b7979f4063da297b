"""LQG: a steady-state Kalman filter on the delay-augmented discrete plant, with discrete LQR.

The design never sees the episode's delay, noise or plant draw: it is made once, on the
published matrices of section 5.2 (like ``lqr``), for a documented nominal delay
(:data:`DESIGN_DELAY` = 2 steps) and the env's control period, and reads the measured angles
only (``obs[0]``, ``obs[1]``; not the env's velocity estimates).

Model, at the control period Δt (exact zero-order hold, :func:`baselines.loop.zoh`)::

    x_{k+1} = Φ x_k + Γ u_k + Γw w_k,    x = [θ1, θ̇1, θ2, θ̇2]
    y_k     = [θ1, θ2]_{k−d} + n_k        (d pairs of delay states)

* Kalman: process noise ``w`` through the magnets' channel (std ``w_std`` rad of equivalent
  tilt per step) and through the torque (std ``torque_std`` N·m), measurement noise of
  std ``angle_std`` rad (default one encoder count over √12, the quantization's). The
  predictor Riccati equation (scipy's DARE) gives P, and the filter gain
  ``L = P Cᵀ (C P Cᵀ + R)⁻¹`` corrects with the newest reading.
* LQR: the discrete LQR of the reduced state ``[θ̇1, θ2, θ̇2]`` with the weights of z
  (11) (``Q = 0.01·I``, ``R = 1``); θ1 is left free, as in the paper.

The controller, with ``ξ_k = x̂_{k|k−1}`` (augmented) and ``u_k = K x̂_{k|k}``::

    u_k     = K (I − L C) ξ_k + K L y_k
    ξ_{k+1} = (A + B K)(I − L C) ξ_k + (A + B K) L y_k
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_discrete_are

from baselines.controllers import StateSpaceController, frozen_realization
from baselines.loop import DiscreteController, plant_model, zoh
from furuta_gym.linear import published_model

__all__ = ["DESIGN_DELAY", "LQGController", "augmented_plant", "lqg_design", "lqr_discrete"]

#: The nominal measurement delay the LQG is designed for, steps (never the env's).
DESIGN_DELAY = 2

#: One 16000-count encoder step over √12: the quantization's standard deviation, rad.
QUANTIZATION_STD = 2 * math.pi / 16000 / math.sqrt(12)


def augmented_plant(
    dt: float, delay: int, model: tuple | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, Bu, Bw, C) of the discrete plant with ``delay`` pairs of delayed readings.

    State ``[θ1, θ̇1, θ2, θ̇2, y[k−1], …, y[k−d]]``; ``C`` reads ``y[k−d]`` (θ1, θ2 now
    when d = 0); ``Bw`` is the magnets' w column of (10). ``model`` is (A, B1, B2) of (10),
    default the published matrices.
    """
    from furuta_gym.config import FurutaConfig

    A4, Bu4, Bw4 = plant_model(FurutaConfig(), published_model() if model is None else model)
    Phi, G = zoh(A4, np.hstack([Bu4, Bw4[:, :1]]), dt)
    n = 4 + 2 * delay
    A = np.zeros((n, n))
    A[:4, :4] = Phi
    Cy = np.zeros((2, n))
    Cy[0, 0] = Cy[1, 2] = 1.0
    if delay:
        A[4:6] = Cy
        for j in range(1, delay):
            A[4 + 2 * j : 6 + 2 * j, 2 + 2 * j : 4 + 2 * j] = np.eye(2)
    C = Cy if delay == 0 else np.eye(n)[n - 2 :]
    Bu = np.zeros((n, 1))
    Bu[:4] = G[:, :1]
    Bw = np.zeros((n, 1))
    Bw[:4] = G[:, 1:]
    return A, Bu, Bw, C


def lqr_discrete(dt: float, model: tuple | None = None) -> np.ndarray:
    """Discrete LQR gain (1, 4) on ``[θ1, θ̇1, θ2, θ̇2]``, 0 on θ1: weights of z (11)."""
    A, _, B2 = published_model() if model is None else model
    Phi, G = zoh(np.asarray(A), np.asarray(B2).reshape(3, 1), dt)
    Q, R = 0.01 * np.eye(3), np.eye(1)
    P = solve_discrete_are(Phi, G, Q, R)
    K3 = -np.linalg.solve(R + G.T @ P @ G, G.T @ P @ Phi)
    return np.hstack([np.zeros((1, 1)), K3])


def lqg_design(
    dt: float,
    *,
    delay: int = DESIGN_DELAY,
    w_std: float = 2e-3,
    torque_std: float = 2e-3,
    angle_std: float = QUANTIZATION_STD,
    model: tuple | None = None,
    name: str = "lqg",
    gain: np.ndarray | None = None,
) -> DiscreteController:
    """The LQG controller's realization (see the module notes).

    Parameters
    ----------
    dt : float
        Control period, s.
    delay : int
        Design measurement delay, steps (default :data:`DESIGN_DELAY`).
    w_std, torque_std, angle_std : float
        Kalman weights: process noise (rad of w, N·m per step) and reading noise (rad).
    model : (A, B1, B2), optional
        Design model; default the published matrices.
    name : str
        The controller's name.
    gain : ndarray, shape (1, 4), optional
        The state-feedback gain on ``[θ1, θ̇1, θ2, θ̇2]`` (N·m per rad, rad/s) that acts on
        the filter's estimate; default :func:`lqr_discrete` (``hinf-delay`` passes its H∞
        gain).

    Raises
    ------
    ValueError
        On a bad argument or if a Riccati equation has no stabilizing solution.
    """
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ValueError(f"delay must be a whole number of steps >= 0, got {delay!r}")
    for label, v in (("w_std", w_std), ("torque_std", torque_std), ("angle_std", angle_std)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be positive, got {v!r}")
    A, Bu, Bw, C = augmented_plant(dt, delay, model)
    W = w_std**2 * Bw @ Bw.T + torque_std**2 * Bu @ Bu.T
    V = angle_std**2 * np.eye(2)
    try:
        P = solve_discrete_are(A.T, C.T, W, V)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"the Kalman Riccati equation has no stabilizing solution: {exc}") from exc
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + V)
    K4 = lqr_discrete(dt, model) if gain is None else np.asarray(gain, dtype=float)
    if K4.shape != (1, 4) or not np.all(np.isfinite(K4)):
        raise ValueError(f"gain must be a finite (1, 4) array, got shape {K4.shape}")
    K = np.hstack([K4, np.zeros((1, 2 * delay))])
    n = A.shape[0]
    ImLC = np.eye(n) - L @ C
    ABK = A + Bu @ K
    Bc = np.zeros((n, 4))
    Bc[:, :2] = ABK @ L
    Dc = np.zeros((1, 4))
    Dc[:, :2] = K @ L
    return DiscreteController(ABK @ ImLC, Bc, K @ ImLC, Dc, dt, name)


class LQGController(StateSpaceController):
    """``lqg``: the LQG of :func:`lqg_design` as a policy (the env's torque limit, period).

    Parameters
    ----------
    delay : int
        Design delay, steps (default :data:`DESIGN_DELAY`); never the env's actual one.
    """

    name = "lqg"

    def __init__(
        self, *, delay: int = DESIGN_DELAY, torque_limit: float = 0.2, dt: float = 0.01
    ) -> None:
        ctrl, rest = lqg_design(dt, delay=delay), None
        if delay == DESIGN_DELAY:  # the committed bits (baselines.designs), checked
            ctrl, rest, _ = frozen_realization(self.name, ctrl)
        super().__init__(ctrl, rest=rest, torque_limit=torque_limit, dt=dt)
