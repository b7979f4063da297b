"""Swing-up by energy control (Åström & Furuta, Automatica 2000), then a delay-tolerant catch.

The policy ``swingup`` for FurutaSwingUp-v0, on the env's measured observation
``[θ1, θ2 (wrapped), θ̇1, θ̇2, c, sin θ2, cos θ2]`` (encoder angles, filtered
velocity estimates), with the interface of :mod:`baselines.controllers`. It
reads columns 0-3 only, so on FurutaHold-v0 and FurutaNav-v0 (whose |θ2| stays
below the catch angle) it is its catch controller. It is designed once, on the
nominal model (Table 2), and is never told the episode's delay, parameters or noise.

Energy pumping
--------------
The pendulum's energy about its joint, 0 upright at rest and -2·m·g·l_cg
hanging at rest, is

    E = ½ J̄z θ̇2² + m g l_cg (cos θ2 - 1).

From (7'), ``J̄z θ̈2 = m g l_cg sin θ2 - m R_h l_cg cos θ2 · θ̈1 + ½(J̄x - J_y) sin 2θ2 θ̇1²``,
so with the disk's acceleration θ̈1 = v as the input,

    dE/dt = -m R_h l_cg cos θ2 · θ̇2 · v   (+ the centrifugal term, small while θ̇1 is).

Åström and Furuta's law drives E to a target E0 with a bounded pivot acceleration::

    v = v_max · sat(k_E (E0 - E) / (m g l_cg)) · sign(-θ̇2 cos θ2) - k_p θ1 - k_d θ̇1

(the last terms keep the disk inside the cable). A Furuta pendulum's disk is not a cart,
and here it is light next to the pendulum (coupling (m R_h l_cg)² / (J̄1 J̄z) = 0.35): a
torque law on T1 directly stalls at E ≈ -0.4 m g l_cg (measured). So v is imposed by
collocated partial feedback linearization (Spong 1994) on the nominal model, solving
(6)-(7') for the T1 that gives θ̈1 = v; that torque is clipped to ``pump_limit`` (then to
the env's limit). sign(0) is taken as +1, so a pendulum hanging exactly at rest is kicked.

Robustness (issue 23). The energy E is computed with the nominal J̄z and m g l_cg, the
PFL with the nominal coupling; under a ±25 % parameter error both are wrong. The law is
set for the worst case, not the nominal:

* the target is above the upright energy, E0 = +0.3 m g l_cg: with J̄z/(m g l_cg) 25 %
  too large in the model, E = 0 is reached at a true energy of -0.4 m g l_cg (the pendulum
  would turn back 53° from the top), and E0 = 0.3 at -0.16 m g l_cg, 33° from the top,
  inside the catch angle (0.6 rad, 34°); the excess at the nominal plant is absorbed by
  the catch;
* v_max = 25 rad/s² (not 50) with the PFL torque capped at 0.18 N·m: the pump does not
  depend on the env's torque limit from 0.18 N·m up (at 0.3 N·m the old law overshot the
  energy and ran into the cable), and the disk excursion stays inside the cable;
* k_E = 4: full pumping until the energy is within 0.25 m g l_cg of the target, so the
  weaker pump of a shorter arm (R_h −25 %) still gets there.

Catch
-----
Inside ``|θ2| < catch_angle`` the catch controller takes over; the pumping resumes only
when ``|θ2| > release_angle`` (hysteresis, so that the switch does not chatter). The
default catch is ``hinf-pole`` (:mod:`baselines.hinf_pole`: H∞ state feedback with its
poles in a damped region, stable up to 4 steps of measurement delay by ``furuta certify``),
where the old ``lqr`` catch was linearly unstable at 2 steps (20 ms). It is memoryless,
so the switch needs no initialization. A catch with a memory (``lqg``, a
:class:`baselines.controllers.StateSpaceController`) has its state initialized at the
switch from the measurements, as the state of its design delay d predicts it: the
estimated state ``[θ1 + dΔt θ̇1, θ̇1, θ2 + dΔt θ̇2, θ̇2]`` and the readings still in
transit ``y[k−j] = θ + (d − j)Δt θ̇`` (θ, θ̇ the measured angles and rates); it runs only
while catching.

The parameters were chosen on validation seeds (900 000 onwards, through the scenarios'
options), never on the scenario seeds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from baselines.controllers import (
    Controller,
    HInfStateFeedback,
    LQRController,
    StateSpaceController,
    control_settings,
)
from baselines.hinf_pole import HInfPoleController
from baselines.loop import DiscreteController
from baselines.lqg import LQGController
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

__all__ = [
    "CATCH_CONTROLLERS",
    "V1_CATCH_CONTROLLERS",
    "SwingUpController",
    "SwingUpV1Controller",
    "pendulum_energy",
    "pfl_torque",
    "switch_initialization",
]

#: Controllers that can catch the pendulum near upright (the first is the default).
CATCH_CONTROLLERS: dict[str, type[Controller]] = {
    "hinf-pole": HInfPoleController,
    "lqg": LQGController,
    "lqr": LQRController,
    "hinf-ideal": HInfStateFeedback,
}

#: The memoryless catches of :class:`SwingUpV1Controller`.
V1_CATCH_CONTROLLERS: dict[str, type[Controller]] = {
    "lqr": LQRController,
    "hinf-ideal": HInfStateFeedback,
}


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


def pfl_torque(
    coef: np.ndarray, theta2: np.ndarray, dtheta1: np.ndarray, dtheta2: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """Collocated partial feedback linearization (Spong 1994): the T1 (N·m) for which
    (6)-(7') give the disk the acceleration θ̈1 = ``v`` (rad/s²), with T2 = 0.

    ``coef`` is :func:`furuta_gym.dynamics.coefficients` of the controller's model; the
    angles and rates are per row (rad, rad/s).
    """
    c, s, co = coef, np.sin(theta2), np.cos(theta2)
    w1, w2 = dtheta1, dtheta2
    mgl, h, jz = c[C_MGL], c[C_H], c[C_JZBAR]
    dj = c[C_JXBAR] - c[C_JY]
    m11 = c[C_J1BAR] + c[C_JXBAR] * s * s + c[C_JY] * co * co
    m12 = h * co
    f2 = dj * s * co * w1 * w1 + mgl * s
    f1 = m11 * v + m12 * (f2 - m12 * v) / jz
    return f1 + c[C_C1] * w1 + 2.0 * dj * s * co * w1 * w2 - h * s * w2 * w2


def _checked(
    params: FurutaParams | None,
    settings: dict[str, Any],
    catch: str | Controller,
    catches: dict[str, type[Controller]],
    torque_limit: float,
    dt: float,
) -> tuple[FurutaParams, Controller]:
    """The model and the catch controller of a swing-up, after checking its settings.

    Raises ValueError naming a bad setting (a non-number, negative or non-finite value,
    ``catch_angle``/``release_angle`` out of order) or an unknown catch.
    """
    model = FurutaParams.table2() if params is None else params
    if not isinstance(model, FurutaParams):
        raise ValueError(f"params must be FurutaParams, got {params!r}")
    for label, value in settings.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{label} must be a number, got {value!r}")
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"{label} must be finite and >= 0, got {value!r}")
    catch_angle, release_angle = settings["catch_angle"], settings["release_angle"]
    if not 0 < catch_angle <= release_angle < math.pi:
        raise ValueError(
            "need 0 < catch_angle <= release_angle < π, got "
            f"catch_angle={catch_angle!r}, release_angle={release_angle!r}"
        )
    if isinstance(catch, Controller):
        return model, catch
    if isinstance(catch, str) and catch in catches:
        return model, catches[catch](torque_limit=torque_limit, dt=dt)
    raise ValueError(f"unknown catch={catch!r}; valid: {', '.join(catches)}")


class SwingUpController(Controller):
    """Energy pumping (Åström-Furuta) with a hysteresis switch to a catch controller.

    Parameters
    ----------
    params : FurutaParams, optional
        The controller's model (default Table 2, the nominal plant; it never
        sees a randomized draw).
    v_max : float
        Bound of the pumping's disk acceleration, rad/s² (default 25).
    k_energy : float
        Gain on the energy error per m·g·l_cg (default 4).
    energy_target : float
        The target energy E0 per m·g·l_cg (default 0.3, above the upright energy 0:
        see the module notes).
    pump_limit : float
        Cap of the pumping torque, N·m (default 0.18), before the env's torque limit.
    k_p, k_d : float
        Centring of the disk (cable limit), 1/s² and 1/s (default 5 and 0).
    catch : {"hinf-pole", "lqg", "lqr", "hinf-ideal"} or Controller
        The controller that holds the pendulum upright (default ``hinf-pole``).
    catch_angle, release_angle : float
        Switch to the catch controller when |θ2| < catch_angle, back to
        pumping when |θ2| > release_angle, rad (defaults 0.6 and 1.0).
    torque_limit, dt : float
        As :class:`baselines.controllers.Controller`.
    """

    name = "swingup"

    def __init__(
        self,
        params: FurutaParams | None = None,
        *,
        v_max: float = 25.0,
        k_energy: float = 4.0,
        energy_target: float = 0.3,
        pump_limit: float = 0.18,
        k_p: float = 5.0,
        k_d: float = 0.0,
        catch: str | Controller = "hinf-pole",
        catch_angle: float = 0.6,
        release_angle: float = 1.0,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        super().__init__(torque_limit=torque_limit, dt=dt)
        self.params, self.catch = _checked(
            params,
            {
                "v_max": v_max,
                "k_energy": k_energy,
                "energy_target": energy_target,
                "pump_limit": pump_limit,
                "k_p": k_p,
                "k_d": k_d,
                "catch_angle": catch_angle,
                "release_angle": release_angle,
            },
            catch,
            CATCH_CONTROLLERS,
            torque_limit,
            dt,
        )
        self.v_max, self.k_energy = float(v_max), float(k_energy)
        self.energy_target, self.pump_limit = float(energy_target), float(pump_limit)
        self.k_p, self.k_d = float(k_p), float(k_d)
        self.catch_angle, self.release_angle = float(catch_angle), float(release_angle)
        self._coef = coefficients(self.params)
        self.catching = np.zeros(0, dtype=bool)
        # A catch with a memory: its realization, run here only while catching.
        self._ss: DiscreteController | None = (
            self.catch.realization if isinstance(self.catch, StateSpaceController) else None
        )
        self._init = None if self._ss is None else switch_initialization(self._ss.order, self.dt)
        self.xi = np.zeros((0, 0 if self._ss is None else self._ss.order))

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> SwingUpController:
        dt, limit = control_settings(env)
        return cls(torque_limit=limit, dt=dt, **kwargs)

    def reset(self) -> None:
        super().reset()
        self.catching = np.zeros(0, dtype=bool)
        self.xi = np.zeros((0, self.xi.shape[1]))

    def discrete_realization(self) -> DiscreteController:
        """The catch controller's realization: what runs near upright (``furuta certify``)."""
        import dataclasses

        return dataclasses.replace(self.catch.discrete_realization(), name=self.name)

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        n = obs.shape[0]
        if self.catching.shape != (n,):
            self.catching = np.zeros(n, dtype=bool)
            self.xi = np.zeros((n, self.xi.shape[1]))
        self.catching[rows] = False  # the first step decides (a row starting upright catches)

    def pump_torque(self, obs: np.ndarray) -> np.ndarray:
        """The energy-pumping torque T1 (N·m, capped at ``pump_limit``) per row."""
        c = self._coef
        th1, th2, w1, w2 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
        mgl, jz = c[C_MGL], c[C_JZBAR]
        co = np.cos(th2)
        energy = 0.5 * jz * w2 * w2 + mgl * (co - 1.0)
        direction = np.where(-w2 * co >= 0.0, 1.0, -1.0)
        gain = np.clip(self.k_energy * (self.energy_target - energy / mgl), -1.0, 1.0)
        v = self.v_max * gain * direction - (self.k_p * th1 + self.k_d * w1)
        torque = pfl_torque(c, th2, w1, w2, v)
        return np.clip(torque, -self.pump_limit, self.pump_limit)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        angle = np.abs(obs[:, 1])
        catching = np.where(self.catching, angle <= self.release_angle, angle < self.catch_angle)
        entering = catching & ~self.catching
        self.catching = catching
        torque = self.pump_torque(obs)
        if not catching.any():
            return torque
        if self._ss is None:
            return np.where(catching, self.catch._torque(obs), torque)
        r, o = self._ss, obs[:, :4]
        if entering.any():
            assert self._init is not None  # set whenever self._ss is
            self.xi[entering] = o[entering] @ self._init.T
        xi, oc = self.xi[catching], o[catching]
        torque[catching] = (xi @ r.Cc.T + oc @ r.Dc.T)[:, 0]
        self.xi[catching] = xi @ r.Ac.T + oc @ r.Bc.T
        return torque


def switch_initialization(order: int, dt: float) -> np.ndarray:
    """The map (order, 4) from the measured ``[θ1, θ2, θ̇1, θ̇2]`` to an LQG catch's state.

    For :func:`baselines.lqg.lqg_design`'s state ``[θ1, θ̇1, θ2, θ̇2, y[k−1], …, y[k−d]]``
    (order 4 + 2d, d its design delay): the measurements taken as d steps old, so the
    estimate is ``θ + dΔt θ̇`` and the readings in transit ``y[k−j] = θ + (d − j)Δt θ̇``.

    Raises
    ------
    ValueError
        If ``order`` is not 4 + 2d.
    """
    if order < 4 or (order - 4) % 2:
        raise ValueError(f"a catch state of order {order} is not [x (4), d readings (2 each)]")
    d = (order - 4) // 2
    M = np.zeros((order, 4))
    # measured columns: 0 θ1, 1 θ2, 2 θ̇1, 3 θ̇2
    M[0, 0], M[0, 2] = 1.0, d * dt
    M[1, 2] = 1.0
    M[2, 1], M[2, 3] = 1.0, d * dt
    M[3, 3] = 1.0
    for j in range(1, d + 1):
        row = 4 + 2 * (j - 1)
        M[row, 0], M[row, 2] = 1.0, (d - j) * dt
        M[row + 1, 1], M[row + 1, 3] = 1.0, (d - j) * dt
    return M


class SwingUpV1Controller(Controller):
    """``swingup-v1``: the swing-up of issue 16, kept unchanged for ``ppo-residual-swingup``.

    The residual agent shipped with issue 16 was trained on this base (its metadata names
    ``swingup-v1``); on :class:`SwingUpController` it never swings up (0 of 300 nominal
    episodes, measured), so its base stays this one, bit for bit. Energy pumping with
    v_max = 50 rad/s², k_E = 1, E0 = 0 and k_p = 40, the PFL torque clipped at the env's
    limit only, and a memoryless catch (``lqr``): unstable at 20 ms of delay.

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

    name = "swingup-v1"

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
        self.params, self.catch = _checked(
            params,
            {
                "v_max": v_max,
                "k_energy": k_energy,
                "k_p": k_p,
                "k_d": k_d,
                "catch_angle": catch_angle,
                "release_angle": release_angle,
            },
            catch,
            V1_CATCH_CONTROLLERS,
            torque_limit,
            dt,
        )
        self.v_max, self.k_energy = float(v_max), float(k_energy)
        self.k_p, self.k_d = float(k_p), float(k_d)
        self.catch_angle, self.release_angle = float(catch_angle), float(release_angle)
        self._coef = coefficients(self.params)
        self.catching = np.zeros(0, dtype=bool)

    @classmethod
    def for_env(cls, env: Any, **kwargs: Any) -> SwingUpV1Controller:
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
        mgl, jz = c[C_MGL], c[C_JZBAR]
        co = np.cos(th2)
        energy = 0.5 * jz * w2 * w2 + mgl * (co - 1.0)
        direction = np.where(-w2 * co >= 0.0, 1.0, -1.0)
        v = self.v_max * np.clip(self.k_energy * (0.0 - energy) / mgl, -1.0, 1.0) * direction
        v -= self.k_p * th1 + self.k_d * w1
        return pfl_torque(c, th2, w1, w2, v)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        angle = np.abs(obs[:, 1])
        self.catching = np.where(
            self.catching, angle <= self.release_angle, angle < self.catch_angle
        )
        torque = self.pump_torque(obs)
        if self.catching.any():
            torque = np.where(self.catching, self.catch._torque(obs), torque)
        return torque
