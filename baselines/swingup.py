"""Swing-up by energy control on the reduced energy, then a delay-tolerant catch.

The policy ``swingup`` for FurutaSwingUp-v0, on the env's measured observation
``[θ1, θ2 (wrapped), θ̇1, θ̇2, c, sin θ2, cos θ2]`` (encoder angles, filtered
velocity estimates), with the interface of :mod:`baselines.controllers`. It
reads columns 0-3 only, so on FurutaHold-v0 and FurutaNav-v0 (whose |θ2| stays
below the catch angle) it is its catch controller. It is designed once, on the
nominal model (Table 2), and is never told the episode's delay, parameters or noise.

Energy pumping (issue 23, second design)
----------------------------------------
With the inertia matrix of (6)-(7'), ``m11 = J̄1 + J̄x sin²θ2 + J_y cos²θ2``,
``m12 = h cos θ2`` (``h = m R_h l_cg``) and ``m22 = J̄z``, the disk's angular momentum is
``p1 = m11 θ̇1 + h cos θ2 θ̇2`` and θ1 is cyclic, so ``ṗ1 = T1 − c1 θ̇1``. The total energy
less the disk's share ``p1² / (2 m11)`` is the *reduced energy*

    E_r = ½ (J̄z − h² cos²θ2 / m11) θ̇2² + m g l_cg (cos θ2 − 1),

0 upright at rest and −2 m g l_cg hanging, whatever the disk does, and

    dE_r/dt = −(h cos θ2 θ̇2 / m11) · (T1 − c1 θ̇1)   (+ a centrifugal term in p1²).

So the sign of −θ̇2 cos θ2, which needs no model, is the sign of torque that pumps. The law
is a torque law on it (Åström & Furuta's energy control, Automatica 2000, with the torque
as the input)::

    T1 = T_p · sat(k_E (E0 − Ê_r) / (m g l_cg)) · sign(−θ̇2 cos θ2) − k_p θ1 − k_d θ̇1,

clipped to the env's limit (T_p = ``pump_limit``, by default the env's limit; the last terms
keep the disk inside the cable). sign(0) is +1, so a pendulum hanging exactly at rest is
kicked. The issue-23 first design (E = ½ J̄z θ̇2² + m g l_cg (cos θ2 − 1) driven through a
PFL acceleration v) got 62 % of swingup-montecarlo: with the light disk (coupling
h² / (J̄1 J̄z) = 0.35) E swings by ±0.4 m g l_cg within one swing as the disk accelerates,
so the law pumped and braked on readings that were not the pendulum's energy, and its PFL
spent the clipped torque on cancelling a reaction that a heavier draw (m g l_cg up to
1.7× with the magnets' 20 g attachment) makes three times larger.

Model error. Ê_r is computed with the nominal model; its kinetic term is where a ±25 %
parameter error lands (h² enters it), and that term is largest low in the swing. So the
energy is *read* only where ``cos θ2 > hold_cos`` (within 112° of upright by default) and
held below, where the pump does most of its work on the last reading from above: near the
top the kinetic term is small and the potential term ``cos θ2 − 1`` is exact. The target
E0 = 0.013 m g l_cg is just above upright and the gain k_E = 1.78 pumps fully until the
reading is within 0.56 m g l_cg of it, so the pendulum arrives slowly and the catch is soft.

Catch
-----
Inside ``|θ2| < catch_angle`` the catch controller takes over; the pumping resumes only
when ``|θ2| > release_angle`` (hysteresis, so that the switch does not chatter, and a
re-pump after a lost catch). The default catch is ``lqg-catch`` (:class:`CatchLQG`: the
LQR gain of ``lqg`` on a Kalman filter with 1 step of delay in its state and heavier process
noise, 10 mN·m of torque and 4 mrad of w per step, so that it trusts its model less; stable
from 0 to 4 steps of delay by ``furuta certify --policy swingup``, delay margin 5 steps). Its
state is initialized at the switch from the measurements, as the state of its design delay
d predicts it: the estimated state ``[θ1 + dΔt θ̇1, θ̇1, θ2 + dΔt θ̇2, θ̇2]`` and the
readings still in transit ``y[k−j] = θ + (d − j)Δt θ̇`` (θ, θ̇ the measured angles and
rates); it runs only while catching. ``catch="lqg"`` (the holding ``lqg``, 2 steps) and the
memoryless ``hinf-pole`` (the first design's, no initialization) are also available; on
the 500 Monte Carlo validation draws (at the first search's law) they swing up 88 % and about
70 %, ``lqg-catch`` 91 %: a heavy draw at 20 ms of delay arrives fast, and a filter that
trusts the nominal model loses it, while a memoryless catch lets it hover outside 1° in the
noise.

The parameters were chosen on validation seeds (900 000 onwards, through the scenarios'
options; :mod:`experiments.studies.swingup_design`; the last search confirmed on 500 fresh
Monte Carlo draws from 980 000), never on the scenario seeds.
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
    frozen_realization,
    row_products,
)
from baselines.hinf_pole import HInfPoleController
from baselines.loop import DiscreteController
from baselines.lqg import LQGController, lqg_design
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
    "CATCH_LQG_DESIGN",
    "V1_CATCH_CONTROLLERS",
    "CatchLQG",
    "SwingUpController",
    "SwingUpV1Controller",
    "pendulum_energy",
    "pfl_torque",
    "reduced_energy",
    "switch_initialization",
]

#: The Kalman design of :class:`CatchLQG`: 1 step of design delay, process noise 4 mrad of w
#: and 10 mN·m of torque per step (``lqg``'s: 2 steps, 2 mrad, 2 mN·m); chosen on validation
#: draws (:mod:`experiments.studies.swingup_design`).
CATCH_LQG_DESIGN: dict[str, float] = {"delay": 1, "w_std": 4e-3, "torque_std": 1e-2}


class CatchLQG(StateSpaceController):
    """``lqg-catch``: :func:`baselines.lqg.lqg_design` (the same LQR gain on a Kalman filter)
    with :data:`CATCH_LQG_DESIGN`'s weights, a filter that trusts its model less: the
    swing-up's catch meets a heavy or delayed plant draw moving fast, as the holding
    ``lqg`` does not. Stable from 0 to 4 steps of delay (``furuta certify --policy
    swingup``)."""

    name = "lqg-catch"

    def __init__(self, *, torque_limit: float = 0.2, dt: float = 0.01) -> None:
        d = CATCH_LQG_DESIGN
        design = lqg_design(
            dt, delay=int(d["delay"]), w_std=d["w_std"], torque_std=d["torque_std"], name=self.name
        )
        # the committed bits (baselines.designs), checked against this design
        design, rest, _ = frozen_realization(self.name, design)
        super().__init__(design, rest=rest, torque_limit=torque_limit, dt=dt)


#: Controllers that can catch the pendulum near upright (the first is the default).
CATCH_CONTROLLERS: dict[str, type[Controller]] = {
    "lqg-catch": CatchLQG,
    "lqg": LQGController,
    "hinf-pole": HInfPoleController,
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


def reduced_energy(coef: np.ndarray, theta2: Any, dtheta2: Any) -> np.ndarray:
    """The pendulum's energy with the disk's momentum taken out, per m·g·l_cg.

    ``E_r / (m g l_cg) = ½ (J̄z − h² cos²θ2 / m11) θ̇2² / (m g l_cg) + cos θ2 − 1`` with
    ``h = m R_h l_cg`` and ``m11 = J̄1 + J̄x sin²θ2 + J_y cos²θ2`` the inertia matrix of
    (6)-(7'): the total energy less the disk's momentum ``p1 = m11 θ̇1 + h cos θ2 θ̇2``
    term ``p1² / (2 m11)``. It is 0 upright at rest and −2 hanging at rest, whatever the
    disk does. ``coef`` is :func:`furuta_gym.dynamics.coefficients` of the controller's
    model; θ2 in rad (0 upright), θ̇2 in rad/s.
    """
    th2 = np.asarray(theta2, dtype=np.float64)
    w2 = np.asarray(dtheta2, dtype=np.float64)
    s, co = np.sin(th2), np.cos(th2)
    m11 = coef[C_J1BAR] + coef[C_JXBAR] * s * s + coef[C_JY] * co * co
    inertia = coef[C_JZBAR] - (coef[C_H] * co) ** 2 / m11
    return 0.5 * inertia * w2 * w2 / coef[C_MGL] + co - 1.0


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
    """A torque energy law on the reduced energy, then a hysteresis switch to a catch.

    Parameters
    ----------
    params : FurutaParams, optional
        The controller's model (default Table 2, the nominal plant; it never
        sees a randomized draw).
    energy_target : float
        The target E0 of the reduced energy, per m·g·l_cg (default 0.013).
    k_energy : float
        Gain on the energy error per m·g·l_cg (default 1.78: full pumping until the
        reduced energy is within 0.56 m·g·l_cg of the target).
    pump_limit : float, optional
        Amplitude of the pumping torque, N·m (default None: the env's torque limit).
    k_p, k_d : float
        Centring of the disk (cable limit), N·m/rad and N·m·s/rad (default 0.0217 and
        0.0101).
    hold_cos : float
        The energy is read where cos θ2 > hold_cos and held below (default -0.37: read
        within 112° of upright).
    catch : {"lqg-catch", "lqg", "hinf-pole", "lqr", "hinf-ideal"} or Controller
        The controller that holds the pendulum upright (default ``lqg-catch``, its state
        initialized at the switch).
    catch_angle, release_angle : float
        Switch to the catch controller when |θ2| < catch_angle, back to
        pumping when |θ2| > release_angle, rad (defaults 0.42 and 0.99).
    torque_limit, dt : float
        As :class:`baselines.controllers.Controller`.
    """

    name = "swingup"

    def __init__(
        self,
        params: FurutaParams | None = None,
        *,
        energy_target: float = 0.013,
        k_energy: float = 1.78,
        pump_limit: float | None = None,
        k_p: float = 0.0217,
        k_d: float = 0.0101,
        hold_cos: float = -0.37,
        catch: str | Controller = "lqg-catch",
        catch_angle: float = 0.42,
        release_angle: float = 0.99,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        super().__init__(torque_limit=torque_limit, dt=dt)
        settings = {
            "energy_target": energy_target,
            "k_energy": k_energy,
            "k_p": k_p,
            "k_d": k_d,
            "catch_angle": catch_angle,
            "release_angle": release_angle,
        }
        if pump_limit is not None:
            settings["pump_limit"] = pump_limit
        self.params, self.catch = _checked(
            params, settings, catch, CATCH_CONTROLLERS, torque_limit, dt
        )
        if isinstance(hold_cos, bool) or not isinstance(hold_cos, (int, float)):
            raise ValueError(f"hold_cos must be a number, got {hold_cos!r}")
        if not -1.0 <= hold_cos < 1.0:
            raise ValueError(f"hold_cos must be in [-1, 1), got {hold_cos!r}")
        self.energy_target, self.k_energy = float(energy_target), float(k_energy)
        self.pump_limit = None if pump_limit is None else float(pump_limit)
        self.k_p, self.k_d, self.hold_cos = float(k_p), float(k_d), float(hold_cos)
        self.catch_angle, self.release_angle = float(catch_angle), float(release_angle)
        self._coef = coefficients(self.params)
        self.catching = np.zeros(0, dtype=bool)
        #: the reduced energy per m g l_cg last read (cos θ2 > hold_cos), per row
        self.held_energy = np.zeros(0)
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

    @property
    def pump_amplitude(self) -> float:
        """The pumping torque's amplitude, N·m: ``pump_limit``, at most the torque limit."""
        limit = self.torque_limit
        return limit if self.pump_limit is None else min(self.pump_limit, limit)

    def reset(self) -> None:
        super().reset()
        self.catching = np.zeros(0, dtype=bool)
        self.held_energy = np.zeros(0)
        self.xi = np.zeros((0, self.xi.shape[1]))

    def discrete_realization(self) -> DiscreteController:
        """The catch controller's realization: what runs near upright (``furuta certify``)."""
        import dataclasses

        return dataclasses.replace(self.catch.discrete_realization(), name=self.name)

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        n = obs.shape[0]
        if self.catching.shape != (n,):
            self.catching = np.zeros(n, dtype=bool)
            self.held_energy = np.zeros(n)
            self.xi = np.zeros((n, self.xi.shape[1]))
        self.catching[rows] = False  # the first step decides (a row starting upright catches)
        self.held_energy[rows] = reduced_energy(self._coef, obs[rows, 1], obs[rows, 3])

    def pump_torque(self, obs: np.ndarray) -> np.ndarray:
        """The energy-pumping torque T1 (N·m, within the torque limit) per row; updates
        :attr:`held_energy` (call once per control step, as ``predict`` does)."""
        th1, th2, w1, w2 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
        co = np.cos(th2)
        live = reduced_energy(self._coef, th2, w2)
        self.held_energy = np.where(co > self.hold_cos, live, self.held_energy)
        direction = np.where(-w2 * co >= 0.0, 1.0, -1.0)
        gain = np.clip(self.k_energy * (self.energy_target - self.held_energy), -1.0, 1.0)
        torque = self.pump_amplitude * gain * direction - (self.k_p * th1 + self.k_d * w1)
        return np.clip(torque, -self.torque_limit, self.torque_limit)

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
            self.xi[entering] = row_products(o[entering], self._init)
        xi, oc = self.xi[catching], o[catching]
        torque[catching] = (row_products(xi, r.Cc) + row_products(oc, r.Dc))[:, 0]
        self.xi[catching] = row_products(xi, r.Ac) + row_products(oc, r.Bc)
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
