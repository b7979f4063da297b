"""Swing-up by energy control (Åström & Furuta, Automatica 2000), then a catch controller.

The policy ``swingup`` for FurutaSwingUp-v0, on the env's measured observation
``[θ1, θ2 (wrapped), θ̇1, θ̇2, c, sin θ2, cos θ2]`` (encoder angles, filtered
velocity estimates), with the interface of :mod:`baselines.controllers`. It
reads columns 0-3 only, so on FurutaHold-v0 and FurutaNav-v0 (whose |θ2| stays
below the catch angle) it is its catch controller.

Energy pumping
--------------
The pendulum's energy about its joint, 0 upright at rest and -2·m·g·l_cg
hanging at rest, is

    E = ½ J̄z θ̇2² + m g l_cg (cos θ2 - 1).

From (7'), ``J̄z θ̈2 = m g l_cg sin θ2 - m R_h l_cg cos θ2 · θ̈1 + ½(J̄x - J_y) sin 2θ2 θ̇1²``,
so with the disk's acceleration θ̈1 = v as the input,

    dE/dt = -m R_h l_cg cos θ2 · θ̇2 · v   (+ the centrifugal term, small while θ̇1 is).

Åström and Furuta's law drives E to the upright energy E0 = 0 with a bounded
pivot acceleration: ``v = v_max · sat(k_E (E0 - E) / (m g l_cg)) · sign(-θ̇2 cos θ2)``.
A Furuta pendulum's disk is not a cart, and here it is light next to the
pendulum (coupling (m R_h l_cg)² / (J̄1 J̄z) = 0.35): a torque law on T1 directly
(the textbook form) trades the pendulum's energy back and forth with the
disk and stalls at E ≈ -0.4 m g l_cg (measured). So v is imposed by
collocated partial feedback linearization (Spong 1994) on the nominal model,
solving (6)-(7') for the T1 that gives θ̈1 = v. The cable limit is respected
by a centring term, ``v -= k_p θ1 + k_d θ̇1``. The torque is then clipped to the
env's limit. sign(0) is taken as +1, so a pendulum hanging exactly at rest is
kicked.

Catch
-----
Inside ``|θ2| < catch_angle`` the catch controller (LQR of the reduced model
(10), or the H∞ state feedback (15)) takes over; the pumping resumes only
when ``|θ2| > release_angle`` (hysteresis, so that the switch does not
chatter). The catch controllers are memoryless, so the switch needs no
initialization.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from baselines.controllers import Controller, HInfStateFeedback, LQRController, control_settings
from furuta_gym.dynamics import (
    C_C1,
    C_H,
    C_J1BAR,
    C_JXBAR,
    C_JY,
    C_JZBAR,
    C_MGL,
    coefficients,
)
from furuta_gym.params import FurutaParams

__all__ = ["CATCH_CONTROLLERS", "SwingUpController", "pendulum_energy"]

#: Memoryless controllers that can catch the pendulum near upright.
CATCH_CONTROLLERS = {"lqr": LQRController, "hinf-ideal": HInfStateFeedback}


def pendulum_energy(params: FurutaParams, theta2: Any, dtheta2: Any) -> np.ndarray:
    """E = ½ J̄z θ̇2² + m g l_cg (cos θ2 - 1), J (0 upright at rest, -2 m g l_cg hanging).

    Parameters
    ----------
    params : FurutaParams
    theta2 : array_like
        Pendulum angle, rad (0 upright).
    dtheta2 : array_like
        Pendulum rate, rad/s.
    """
    th2 = np.asarray(theta2, dtype=np.float64)
    w2 = np.asarray(dtheta2, dtype=np.float64)
    return 0.5 * params.Jz_bar * w2**2 + params.mgl * (np.cos(th2) - 1.0)


class SwingUpController(Controller):
    """Energy pumping (Åström-Furuta) with a hysteresis switch to a catch controller.

    Parameters
    ----------
    params : FurutaParams, optional
        The controller's model (default Table 2, the nominal plant; it never
        sees a randomized draw).
    v_max : float
        Bound of the pumping's disk acceleration, rad/s² (default 50).
    k_energy : float
        Gain on the energy error per m·g·l_cg (default 1: full pumping until
        the pendulum is within m·g·l_cg of the upright energy; at 10 the energy
        overshoots and the catch fails in most episodes, measured).
    k_p, k_d : float
        Centring of the disk (cable limit), 1/s² and 1/s (default 40 and 0).
    catch : {"lqr", "hinf-ideal"}
        The controller that holds the pendulum upright (default LQR).
    catch_angle, release_angle : float
        Switch to the catch controller when |θ2| < catch_angle, back to
        pumping when |θ2| > release_angle, rad (defaults 0.4 and 0.8).
    torque_limit, dt : float
        As :class:`baselines.controllers.Controller`.
    """

    name = "swingup"

    def __init__(
        self,
        params: FurutaParams | None = None,
        *,
        v_max: float = 50.0,
        k_energy: float = 1.0,
        k_p: float = 40.0,
        k_d: float = 0.0,
        catch: str | Controller = "lqr",
        catch_angle: float = 0.4,
        release_angle: float = 0.8,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        super().__init__(torque_limit=torque_limit, dt=dt)
        self.params = FurutaParams.table2() if params is None else params
        if not isinstance(self.params, FurutaParams):
            raise ValueError(f"params must be FurutaParams, got {params!r}")
        for label, value in (
            ("v_max", v_max),
            ("k_energy", k_energy),
            ("k_p", k_p),
            ("k_d", k_d),
            ("catch_angle", catch_angle),
            ("release_angle", release_angle),
        ):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{label} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{label} must be finite and >= 0, got {value!r}")
        if not 0 < catch_angle <= release_angle < math.pi:
            raise ValueError(
                "need 0 < catch_angle <= release_angle < π, got "
                f"catch_angle={catch_angle!r}, release_angle={release_angle!r}"
            )
        if isinstance(catch, Controller):
            self.catch = catch
        elif catch in CATCH_CONTROLLERS:
            self.catch = CATCH_CONTROLLERS[catch](torque_limit=torque_limit, dt=dt)
        else:
            raise ValueError(f"unknown catch={catch!r}; valid: {', '.join(CATCH_CONTROLLERS)}")
        self.v_max, self.k_energy = float(v_max), float(k_energy)
        self.k_p, self.k_d = float(k_p), float(k_d)
        self.catch_angle, self.release_angle = float(catch_angle), float(release_angle)
        self._coef = coefficients(self.params)
        self.catching = np.zeros(0, dtype=bool)

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> SwingUpController:
        dt, limit = control_settings(env)
        return cls(torque_limit=limit, dt=dt, **kwargs)

    def reset(self) -> None:
        super().reset()
        self.catching = np.zeros(0, dtype=bool)

    def discrete_realization(self) -> Any:
        """The catch controller's realization: near upright (|θ2| < catch_angle, where a
        linear certificate applies) this controller is its catch controller, which is
        memoryless, so the switch adds no state (``furuta certify --policy swingup``)."""
        return self.catch.discrete_realization()

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        if self.catching.shape != (obs.shape[0],):
            self.catching = np.zeros(obs.shape[0], dtype=bool)
        self.catching[rows] = np.abs(obs[rows, 1]) < self.catch_angle

    def pump_torque(self, obs: np.ndarray) -> np.ndarray:
        """The energy-pumping torque T1 (N·m, before the torque limit) per row."""
        c = self._coef
        th1, th2, w1, w2 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
        mgl, h, jz = c[C_MGL], c[C_H], c[C_JZBAR]
        s, co = np.sin(th2), np.cos(th2)
        energy = 0.5 * jz * w2 * w2 + mgl * (co - 1.0)
        direction = np.where(-w2 * co >= 0.0, 1.0, -1.0)
        v = self.v_max * np.clip(self.k_energy * (0.0 - energy) / mgl, -1.0, 1.0) * direction
        v -= self.k_p * th1 + self.k_d * w1
        # Collocated PFL: the T1 for which (6)-(7') give θ̈1 = v (T2 = 0, nominal model).
        dj = c[C_JXBAR] - c[C_JY]
        m11 = c[C_J1BAR] + c[C_JXBAR] * s * s + c[C_JY] * co * co
        m12 = h * co
        f2 = dj * s * co * w1 * w1 + mgl * s
        f1 = m11 * v + m12 * (f2 - m12 * v) / jz
        return f1 + c[C_C1] * w1 + 2.0 * dj * s * co * w1 * w2 - h * s * w2 * w2

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        angle = np.abs(obs[:, 1])
        self.catching = np.where(
            self.catching, angle <= self.release_angle, angle < self.catch_angle
        )
        torque = self.pump_torque(obs)
        if self.catching.any():
            torque = np.where(self.catching, self.catch._torque(obs), torque)
        return torque
