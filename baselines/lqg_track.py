"""``lqg-track``: the ``lqg`` design plus command feedforward, a disk-velocity reference.

Every other baseline only reacts to the magnets' tilt; the command ``c ∈ {−1, 0, +1}`` is in
the observation (``obs[4]``), where the agents see it too. ``lqg-track`` turns it into a
disk-velocity reference and tracks it with the ``lqg`` loop (:mod:`baselines.lqg`: the same
Kalman filter on the delay-augmented plant, designed once for :data:`DESIGN_DELAY` = 2 steps,
and the same discrete LQR ``K`` of z (11)). It is never told the episode's delay, parameters or
noise; it reads the measured angles and the command only.

Reference
---------
1. **Shaping.** The command sets the target speed ``v·c`` (``v`` = :data:`TRACK_SPEED` rad/s;
   c = +1 turns the disk clockwise, +θ1, the way the right coil's pull does, fig. 11), through
   a lead of strength β (:data:`TRACK_BOOST`) and time constant τ_b (:data:`TRACK_BOOST_TAU`)::

       r_k = v (c_k + β (c_k − f_k)),    f_k = a f_{k−1} + (1 − a) c_k,    a = exp(−Δt/τ_b)

   (``f`` a low-pass of the command; β = 0 or τ_b = 0: ``r_k = v c_k``). A press kicks the
   reference to ``v (1 + β a)`` and lets it decay to v in about τ_b; a release sends it to
   ``−β a v`` first ("braking on release") and then back to 0. It is linear, so ``furuta
   certify`` covers the whole path.
2. **Reference state, solved from (10).** A steady disk speed ``θ̇1 = r`` with the pendulum
   still (``θ̇2 = 0``, θ̈1 = θ̈2 = 0) needs, from the rows θ̈1 and θ̈2 of ``A x + B2 u = 0``::

       [[A[0,1], B2[0]], [A[2,1], B2[2]]] · [θ2*, u*] = −[A[0,0], A[2,0]] · r

   (:func:`reference_state`). On the published matrices ``θ2* = 0`` (to rounding) and
   ``u* = c1 r`` (the torque that balances the disk's viscous friction, c1 = 3.57e-3 N·m·s).
3. **Control.** With ``x_ref = [·, r, θ2*, 0]`` on ``[θ1, θ̇1, θ2, θ̇2]`` (θ1 left free: K has
   no θ1 entry) and the Kalman estimate ``x̂_{k|k}``::

       u_k = K (x̂_{k|k} − x_ref) + u* = K x̂_{k|k} + N r_k,    N = (u* − K x_ref)/r

   and the filter's prediction is fed the torque applied, ``ξ_{k+1} = A x̂_{k|k} + Bu u_k``:
   the ``lqg`` realization plus a reference input ``(Bu N, N)`` (:func:`lqg_track_design`).

The feedback loop (from the measurements to the torque) is exactly ``lqg``'s, so its
stability, margins and delay margin are ``lqg``'s; ``furuta certify`` adds the loop from the
command to the disk velocity (its DC gain and step response,
:func:`baselines.loop.command_response`).

The design parameters (v, β, τ_b) were chosen on the validation episodes of ``furuta tune``
(the operator scenario's options from seed 510 000 on, disjoint from every evaluation
scenario's; :mod:`experiments.studies.track_design`), never on the evaluation seeds, by the
protocol's own order (fewest falls, then most episodes navigated, then the lowest RMS tracking)
among the grid points whose RMS torque stays within 1.8× ``hinf``'s there. The choice is the
plain step v = 0.12 rad/s (no lead): 15.9° against ``hinf``'s 17.5° on those episodes (0.905×),
every episode navigated. Faster or lead-shaped references track up to 0.86× ``hinf`` but tilt
the pendulum past the held bound of 1° (0.18 rad/s with β = 1: held in none of the episodes),
so the protocol counts them as not navigated.
"""

from __future__ import annotations

import math

import numpy as np

from baselines.controllers import StateSpaceController, frozen_realization, row_products
from baselines.loop import CommandPath, DiscreteController
from baselines.lqg import DESIGN_DELAY, augmented_plant, lqg_design, lqr_discrete
from furuta_gym.linear import published_model

__all__ = [
    "TRACK_BOOST",
    "TRACK_BOOST_TAU",
    "TRACK_SPEED",
    "LQGTrackController",
    "lqg_track_design",
    "reference_state",
]

#: Disk-velocity reference per unit command, rad/s (chosen on validation seeds).
TRACK_SPEED = 0.12
#: Lead β of the reference shaping: a kick of about β·v on a press, a brake of about β·v on a
#: release (0: the plain step v·c, the validation choice).
TRACK_BOOST = 0.0
#: Time constant τ_b of the lead's decay, s (no effect with β = 0).
TRACK_BOOST_TAU = 0.0


def reference_state(speed: float, model: tuple | None = None) -> tuple[float, float]:
    """Steady ``(θ2*, u*)`` (rad, N·m) of (10) for a disk turning at ``speed`` rad/s.

    Solves the θ̈1 and θ̈2 rows of ``A x + B2 u = 0`` at ``x = [speed, θ2*, 0]`` (the θ2 row,
    ``θ̇2 = 0``, holds by construction). ``model`` is (A, B1, B2) of (10), default the
    published matrices.

    Raises
    ------
    ValueError
        If ``speed`` is not finite or the 2×2 system is singular.
    """
    if not math.isfinite(speed):
        raise ValueError(f"speed must be finite, got {speed!r}")
    A, _, B2 = published_model() if model is None else model
    A = np.asarray(A, dtype=np.float64)
    B2 = np.asarray(B2, dtype=np.float64).reshape(3)
    M = np.array([[A[0, 1], B2[0]], [A[2, 1], B2[2]]])
    if abs(np.linalg.det(M)) < 1e-12 * max(1.0, float(np.abs(M).max()) ** 2):
        raise ValueError("the steady-state equations of (10) are singular for this model")
    theta2, u = np.linalg.solve(M, -np.array([A[0, 0], A[2, 0]]) * speed)
    return float(theta2), float(u)


def lqg_track_design(
    dt: float,
    *,
    delay: int = DESIGN_DELAY,
    model: tuple | None = None,
    name: str = "lqg-track",
) -> tuple[DiscreteController, np.ndarray, np.ndarray]:
    """The ``lqg`` realization and its reference input: ``(controller, Br, Dr)``.

    ``u_k = Cc ξ + Dc o + Dr r_k``, ``ξ_{k+1} = Ac ξ + Bc o + Br r_k`` with ``r_k`` the reference
    disk speed (rad/s); ``Br`` has shape (nc, 1), ``Dr`` (1, 1) (N·m per rad/s).

    Parameters
    ----------
    dt : float
        Control period, s.
    delay : int
        Design measurement delay, steps.
    model : (A, B1, B2), optional
        Design model; default the published matrices.
    """
    ctrl = lqg_design(dt, delay=delay, model=model, name=name)
    _, Bu, _, _ = augmented_plant(dt, delay, model)
    K = np.hstack([lqr_discrete(dt, model), np.zeros((1, 2 * delay))])
    theta2, u_ref = reference_state(1.0, model)
    x_ref = np.zeros(K.shape[1])
    x_ref[1], x_ref[2] = 1.0, theta2
    N = np.array([[u_ref - float((K @ x_ref)[0])]])
    return ctrl, Bu @ N, N


def _pole(tau: float, dt: float) -> float:
    return 0.0 if tau == 0.0 else math.exp(-dt / tau)


class LQGTrackController(StateSpaceController):
    """``lqg-track``: ``lqg`` plus the command's disk-velocity feedforward (module notes).

    Parameters
    ----------
    speed : float
        Reference disk speed per unit command v, rad/s (> 0; default :data:`TRACK_SPEED`).
    boost : float
        Lead β of the reference shaping (≥ −1; default :data:`TRACK_BOOST`); β < 0 blends the
        step with a lag (β = −1: a first-order lag of τ_b).
    boost_tau : float
        Time constant τ_b of the lead, s (≥ 0; default :data:`TRACK_BOOST_TAU`).
    delay : int
        Design delay, steps (default :data:`DESIGN_DELAY`); never the env's actual one.
    """

    name = "lqg-track"

    def __init__(
        self,
        *,
        speed: float = TRACK_SPEED,
        boost: float = TRACK_BOOST,
        boost_tau: float = TRACK_BOOST_TAU,
        delay: int = DESIGN_DELAY,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number of rad/s, got {speed!r}")
        for label, value, low in (("boost", boost, -1.0), ("boost_tau", boost_tau, 0.0)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= low):
                raise ValueError(f"{label} must be a number >= {low:g}, got {value!r}")
        ctrl, self._Br, self._Dr = lqg_track_design(dt, delay=delay)
        rest = None
        if delay == DESIGN_DELAY:  # the committed bits (baselines.designs), checked
            ctrl, rest, ff = frozen_realization(self.name, ctrl, Br=self._Br, Dr=self._Dr)
            self._Br, self._Dr = ff["Br"], ff["Dr"]
        super().__init__(ctrl, rest=rest, torque_limit=torque_limit, dt=dt)
        self.speed, self.boost, self.boost_tau = float(speed), float(boost), float(boost_tau)
        self._a = _pole(self.boost_tau, self.dt)
        # r_k = g_c c_k + g_f f_{k-1},  f_k = a f_{k-1} + (1 - a) c_k
        self._gc = self.speed * (1.0 + self.boost * self._a)
        self._gf = -self.speed * self.boost * self._a
        self.f = np.zeros(0)

    def reset(self) -> None:
        super().reset()
        self.f = np.zeros(0)

    def reference(self, command: np.ndarray) -> np.ndarray:
        """Reference disk speeds r (rad/s) of the commands' history ``command`` (K,) from rest."""
        f, out = 0.0, []
        for c in np.asarray(command, dtype=np.float64):
            out.append(self._gc * c + self._gf * f)
            f = self._a * f + (1.0 - self._a) * c
        return np.array(out)

    def command_path(self) -> CommandPath:
        """The linear path from the command c to the torque (what
        :func:`baselines.loop.command_response` closes around the plant).

        States ``[ξ, f]``: the ``lqg`` states, then the lead's low-pass of the command.
        """
        a = self._a
        r = self.realization
        nc = r.order
        Ac = np.zeros((nc + 1, nc + 1))
        Ac[:nc, :nc] = r.Ac
        Ac[:nc, nc:] = self._Br * self._gf
        Ac[nc, nc] = a
        Bc = np.vstack([r.Bc, np.zeros((1, r.Bc.shape[1]))])
        Cc = np.hstack([r.Cc, self._Dr * self._gf])
        ctrl = DiscreteController(Ac, Bc, Cc, r.Dc, r.dt, self.name)
        Bcmd = np.vstack([self._Br * self._gc, [[1.0 - a]]])
        return CommandPath(ctrl, Bcmd, self._Dr * self._gc)

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        super()._start_rows(obs, rows)
        if self.f.shape[0] != obs.shape[0]:
            self.f = np.zeros(obs.shape[0])
        self.f[rows] = np.clip(obs[rows, 4], -1.0, 1.0)

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        c = np.clip(obs[:, 4], -1.0, 1.0)
        ref = self._gc * c + self._gf * self.f
        self.f = self._a * self.f + (1.0 - self._a) * c
        r = self.realization
        o = obs[:, :4]
        u = row_products(self.xi, r.Cc) + row_products(o, r.Dc) + ref[:, None] * self._Dr.T
        self.xi = row_products(self.xi, r.Ac) + row_products(o, r.Bc) + ref[:, None] * self._Br.T
        return u[:, 0]
