"""``lqg-track``: the ``lqg`` loop plus a 2-DOF command reference (a planned trajectory).

Every other baseline only reacts to the magnets' tilt; the command ``c ∈ {−1, 0, +1}`` is in
the observation (``obs[4]``), where the agents see it too. ``lqg-track`` turns it into a
planned disk-velocity trajectory and tracks it with the ``lqg`` loop (:mod:`baselines.lqg`:
the same Kalman filter on the delay-augmented plant, designed once for :data:`DESIGN_DELAY`
= 2 steps, the same discrete LQR ``K`` of z (11), the same committed bits). It is never told
the episode's delay, parameters or noise; it reads the measured angles and the command only,
and uses the nominal magnet model (:class:`furuta_gym.commands.MDCParams` defaults) only.

Reference (a linear generator driven by c; :func:`reference_design`)
----------------------------------------------------------------------
The discrete plant is (10) at the control period Δt with a zero-order hold, the magnets as
the torque ``m g l_cg w`` they are in the simulator (the first column of B1)::

    x_{k+1} = Φ x_k + Γ u_k + Γw w_k,    x = [θ̇1, θ2, θ̇2]                       (10, ZOH)

1. **Speed profile.** The flat output ``y = q x`` of (Φ, Γ) (``q Γ = q Φ Γ = 0``) is the
   command through a finite impulse response, ``y_k = s Σ_j h_j c_{k−3−j}``: ``h`` is a box
   of :data:`TRACK_ACCEL_TIME` (constant acceleration) smoothed twice by boxes of
   :data:`TRACK_JERK_TIME` (bounded jerk), sum 1, and ``s`` makes the cruise disk speed
   :data:`TRACK_SPEED` rad/s per unit command. An optional lead ``β``
   (:data:`TRACK_LEAD`) adds ``β`` of the box and takes it back over the next box
   (``h ∝ (1 + β) box − β box(shifted)``): the disk overshoots on a press and brakes past
   zero on a release, cutting the reference's lag by ``β`` × the acceleration time.
2. **The magnets' nominal pull.** ``w_k`` is a share μ (:data:`TRACK_MAGNETS`) of the
   nominal tilt :data:`MAGNET_TILT` times the coil model ``1/((τ s + 1)(τ s/2 + 1))``
   (τ = :data:`COIL_TAU`; its step response is the current squared ``(1 − e^{−t/τ})²`` of a
   press from rest, commands.py), driven by the command two steps late and averaged over
   each step. With μ = 1 the plan leans the pendulum off the whole pull and the disk cruises
   at v; with μ < 1 the rest of the pull is left to the loop, as in ``lqg``, and drives the
   disk on top of v at once (the coils act within 30 ms, the plan 30 ms late and smoothed).
3. **Inversion.** Since (Φ, Γ) is flat, the reference state and torque follow from
   ``y_k … y_{k+3}`` and ``w_k … w_{k+2}``, all known at step k (hence the 3 and 2 steps
   of lag)::

       x_ref,k = T⁻¹ [y_k,  y_{k+1} − qΓw w_k,  y_{k+2} − qΦΓw w_k − qΓw w_{k+1}],
       T = [q; qΦ; qΦ²]
       u_ff,k  = (y_{k+3} − qΦ³ x_ref,k − qΦ²Γw w_k − qΦΓw w_{k+1} − qΓw w_{k+2}) / (qΦ²Γ)

   so ``x_ref,k+1 = Φ x_ref,k + Γ u_ff,k + Γw w_k`` holds exactly: the planned lean
   ``θ2_ref``, its rate and the torque are the ones the acceleration and the planned pull
   need (with μ = 1, at cruise ``θ2_ref = −w``: the pendulum leans off the pull instead of
   the disk running away; while accelerating the pull supplies part of the lean).
4. **Control.** ``u_k = K (x̂_{k|k} − x_ref,k) + u_ff,k`` with the ``lqg`` estimate, and the
   filter predicts with the torque and the planned magnets,
   ``ξ_{k+1} = A x̂_{k|k} + Bu u_k + Bw w_k``: the ``lqg`` realization plus the inputs
   ``e_k = u_ff,k − K x_ref,k`` (torque, N·m) and ``w_k``. When the plant is nominal and the
   pull planned for (μ = 1) the filter's estimate is the plan and the loop only corrects
   errors; the share of the pull not planned for it takes as ``lqg`` does.

Everything is linear in c, so ``furuta certify`` closes the whole path from the command to
the disk velocity (:meth:`LQGTrackController.command_path`,
:func:`baselines.loop.command_response`). The feedback loop (measurements → torque) is
exactly ``lqg``'s, so its stability, margins and delay margin are ``lqg``'s. A command of 0
throughout leaves the generator at rest and the controller is ``lqg`` bit for bit.

Choice (validation seeds only; :mod:`experiments.studies.track_design`)
-------------------------------------------------------------------------
Chosen on the operator and pulse validation episodes of ``furuta tune`` (seeds 510 000 and
500 000 on) and on Monte Carlo plant draws of the ``montecarlo`` scenario's ranges (seeds
530 000 on, nominal sensors), all disjoint from every evaluation seed: among the grid points
within 1.8× ``hinf``'s torque on the operator and pulse episodes whose worst operator lean
stays ≤ 0.75°, the fewest falls, then the most operator episodes navigated, then the lowest
operator tracking. The choice, v = 0.16 rad/s, 1.4 s of acceleration, 0.1 s of jerk, no lead,
μ = 0, tracks at 16.25° against ``hinf``'s 17.53° there (0.927×, worst lean 0.60°, every
episode navigated; 0.84 of the Monte Carlo draws navigated; 1.53× ``hinf``'s pulse torque).
Every point tracking better than 0.92× leans the pendulum by 0.87° or more (0.910× at 0.96°,
navigated in 0.26 of the draws).

Evaluation (``furuta evaluate --policy lqg-track --policy hinf --policy lqg --scenario hold
--scenario pulses --scenario operator --scenario montecarlo --scenario delay@40ms``): operator
15.8° = 0.94× ``hinf``'s 16.7° (the target ≤ 0.9× is missed), every nominal episode
navigated, no fall anywhere, Monte Carlo navigated 0.48, 40 ms navigated 1.00, RMS torque
0.78× ``hinf`` (operator) and 1.57× (pulses). The evaluation was run twice: a first choice
(v = 0.25 rad/s, 0.8 s, μ = 1, by a rule that capped the operator torque only) gave operator
16.2° (0.97×), Monte Carlo navigated 0.64 and 2.34× ``hinf``'s pulse torque (target ≤ 2×);
the rule's cap on the pulse validation episodes and its lean margin were added after that.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from baselines.controllers import StateSpaceController, frozen_realization, row_products
from baselines.designs import frozen
from baselines.loop import CommandPath, DiscreteController, zoh
from baselines.lqg import DESIGN_DELAY, augmented_plant, lqg_design, lqr_discrete
from furuta_gym.commands import MDCParams
from furuta_gym.linear import published_model

__all__ = [
    "COIL_TAU",
    "MAGNET_TILT",
    "PLAN_LAG",
    "TRACK_ACCEL_TIME",
    "TRACK_JERK_TIME",
    "TRACK_LEAD",
    "TRACK_MAGNETS",
    "TRACK_SPEED",
    "LQGTrackController",
    "reference_design",
    "reference_state",
    "speed_kernel",
]

#: Cruise disk speed per unit command v, rad/s (chosen on validation seeds).
TRACK_SPEED = 0.16
#: Duration of the constant-acceleration part of the speed profile, s (validation choice).
TRACK_ACCEL_TIME = 1.4
#: Duration of each of the two smoothing boxes (bounded jerk), s (validation choice).
TRACK_JERK_TIME = 0.1
#: Lead β of the speed profile: overshoot on a press, braking past 0 on a release (0: none).
TRACK_LEAD = 0.0
#: Share of the magnets' nominal pull the plan counts on (1: planned for, the pendulum leans
#: off it; 0: left to the loop, as ``lqg`` does, so the pull adds its own drift to v).
TRACK_MAGNETS = 0.0
#: Nominal equivalent tilt of one coil at full current, rad (``MDCParams().w0``; never the
#: episode's draw).
MAGNET_TILT = MDCParams().w0
#: Nominal coil time constant τ_coil, s (``MDCParams().tau_coil``).
COIL_TAU = MDCParams().tau_coil
#: Steps the flat output's plan lags the command (u_k needs y_{k+3}).
PLAN_LAG = 3
#: Steps the planned magnets lag the command (u_k needs w_{k+2}).
COIL_LAG = 2


def reference_state(speed: float, model: tuple | None = None) -> tuple[float, float]:
    """Steady ``(θ2*, u*)`` (rad, N·m) of (10) for a disk turning at ``speed`` rad/s, magnets off.

    Solves the θ̈1 and θ̈2 rows of ``A x + B2 u = 0`` at ``x = [speed, θ2*, 0]``. ``model`` is
    (A, B1, B2) of (10), default the published matrices.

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


def speed_kernel(accel_steps: int, jerk_steps: int, lead: float = 0.0) -> np.ndarray:
    """The impulse response ``h`` (sum 1) of the speed profile, per control step.

    A box of ``accel_steps`` (with ``lead`` β: ``(1 + β)`` of it, then ``−β`` of a box of the
    same length right after), smoothed twice by a box of ``jerk_steps``.
    """
    box = np.ones(accel_steps) / accel_steps
    h = np.concatenate([(1.0 + lead) * box, -lead * box]) if lead else box
    for _ in range(2):
        h = np.convolve(h, np.ones(jerk_steps) / jerk_steps)
    return h / h.sum()


def _coil(dt: float, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """(transition (2, 3) on [m1, m2, c̃], step mean of m2 (1, 3)) of the coil model."""
    M = np.zeros((3, 3))
    M[0, 0], M[0, 2] = -2.0 / tau, 2.0 / tau
    M[1, 1], M[1, 0] = -1.0 / tau, 1.0 / tau
    big = np.zeros((6, 6))
    big[:3, :3], big[:3, 3:] = M, np.eye(3)
    E = expm(big * dt)
    return E[:2, :3], E[1:2, 3:] / dt


def reference_design(
    dt: float,
    *,
    speed: float = TRACK_SPEED,
    accel_time: float = TRACK_ACCEL_TIME,
    jerk_time: float = TRACK_JERK_TIME,
    lead: float = TRACK_LEAD,
    magnets: float = TRACK_MAGNETS,
    model: tuple | None = None,
) -> dict[str, np.ndarray]:
    """The generator and the plan of ``lqg-track`` (module notes), at the period ``dt`` (s).

    Generator state ``g = [c_{k−1}, …, c_{k−N}, m1, m2]`` (past commands, coil model);
    ``g_{k+1} = Fg g_k + Gg c_k``. The plan, as rows on ``[g_k, c_k]``: ``X`` (3, ·) gives
    ``x_ref,k = [θ̇1, θ2, θ̇2]``, ``U`` (1, ·) the feedforward torque u_ff,k (N·m) and ``W``
    (1, ·) the planned tilt w_k (rad). ``magnets`` scales the nominal tilt in the plan (0:
    plan as if the coils were off, and let the loop take their pull as ``lqg`` does); ``Wn``
    is the nominal tilt itself (for ``furuta certify``). Also returns ``Phi, Gam, Gw``, the
    ZOH plant (10) it inverts, and the kernel ``h``.
    """
    A, B1, B2 = published_model() if model is None else model
    A = np.asarray(A, dtype=np.float64)
    B2 = np.asarray(B2, dtype=np.float64).reshape(3, 1)
    E = np.asarray(B1, dtype=np.float64)[:, :1]
    Phi, GG = zoh(A, np.hstack([B2, E]), dt)
    Gam, Gw = GG[:, :1], GG[:, 1:]
    h = speed_kernel(max(1, round(accel_time / dt)), max(1, round(jerk_time / dt)), lead)
    N = h.size + PLAN_LAG - 1
    ng = N + 2
    nz = ng + 1
    coil, coil_mean = _coil(dt, COIL_TAU)
    tilt = magnets * MAGNET_TILT

    def past(j: int) -> np.ndarray:  # c_{k−j} as a row on [g, c]
        r = np.zeros((1, nz))
        r[0, ng if j == 0 else j - 1] = 1.0
        return r

    Fg = np.zeros((ng, ng))
    Gg = np.zeros((ng, 1))
    Gg[0, 0] = 1.0
    for j in range(1, N):
        Fg[j, j - 1] = 1.0
    Fg[N:, N:] = coil[:, :2]
    Fg[N:, COIL_LAG - 1] = coil[:, 2]

    def y(i: int) -> np.ndarray:  # y_{k+i} / s
        return sum(hj * past(PLAN_LAG + j - i) for j, hj in enumerate(h))

    def coil_rows(i: int) -> np.ndarray:  # w_{k+i} per unit tilt: the coil from m_k, driven
        m = np.zeros((2, nz))  # by c_{k−2}, c_{k−1}, …
        m[:, N : N + 2] = np.eye(2)
        for t in range(i):
            m = coil[:, :2] @ m + coil[:, 2:] @ past(COIL_LAG - t)
        return coil_mean[:, :2] @ m + coil_mean[:, 2:] @ past(COIL_LAG - i)

    w0, w1, w2 = (tilt * coil_rows(i) for i in range(3))
    ctrb = np.hstack([Gam, Phi @ Gam, Phi @ Phi @ Gam])
    q = np.linalg.solve(ctrb.T, np.array([0.0, 0.0, 1.0]))[None, :]
    Tinv = np.linalg.inv(np.vstack([q, q @ Phi, q @ Phi @ Phi]))
    qGw, qPGw, qP2Gw = (float((q @ P @ Gw)[0, 0]) for P in (np.eye(3), Phi, Phi @ Phi))
    qP3, qP2G = q @ np.linalg.matrix_power(Phi, 3), float((q @ Phi @ Phi @ Gam)[0, 0])

    def plan(s: float) -> tuple[np.ndarray, np.ndarray]:
        X = Tinv @ np.vstack([s * y(0), s * y(1) - qGw * w0, s * y(2) - qPGw * w0 - qGw * w1])
        U = (s * y(3) - qP3 @ X - qP2Gw * w0 - qPGw * w1 - qGw * w2) / qP2G
        return X, U

    held = np.zeros(nz)  # c = 1 for ever: every past command 1, the coil model at 1
    held[:N], held[N : N + 2], held[ng] = 1.0, 1.0, 1.0
    a0 = float((plan(0.0)[0] @ held)[0])
    a1 = float((plan(1.0)[0] @ held)[0]) - a0
    X, U = plan((speed - a0) / a1)
    return {
        "Fg": Fg,
        "Gg": Gg,
        "X": X,
        "U": U,
        "W": w0,
        "Wn": MAGNET_TILT * coil_rows(0),  # the coils' nominal pull, planned for or not
        "Phi": Phi,
        "Gam": Gam,
        "Gw": Gw,
        "h": h,
    }


class LQGTrackController(StateSpaceController):
    """``lqg-track``: ``lqg`` plus the planned reference of the command (module notes).

    Parameters
    ----------
    speed : float
        Cruise disk speed per unit command, rad/s (> 0; default :data:`TRACK_SPEED`).
    accel_time, jerk_time : float
        Acceleration and smoothing times of the speed profile, s (≥ one step each).
    lead : float
        Lead β of the profile (≥ 0; default :data:`TRACK_LEAD`).
    magnets : float
        Share of the nominal magnets in the plan (≥ 0; default :data:`TRACK_MAGNETS`).
    delay : int
        Design delay, steps (default :data:`DESIGN_DELAY`); never the env's actual one.
    """

    name = "lqg-track"

    def __init__(
        self,
        *,
        speed: float = TRACK_SPEED,
        accel_time: float = TRACK_ACCEL_TIME,
        jerk_time: float = TRACK_JERK_TIME,
        lead: float = TRACK_LEAD,
        magnets: float = TRACK_MAGNETS,
        delay: int = DESIGN_DELAY,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number of rad/s, got {speed!r}")
        for label, value in (("accel_time", accel_time), ("jerk_time", jerk_time)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= dt):
                raise ValueError(f"{label} must be at least one control step, got {value!r}")
        for label, value in (("lead", lead), ("magnets", magnets)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{label} must be a number >= 0, got {value!r}")
        ctrl, rest = lqg_design(dt, delay=delay), None
        if delay == DESIGN_DELAY:  # lqg's committed bits: a zero command is lqg exactly
            ctrl, rest, _ = frozen_realization("lqg", ctrl)
        super().__init__(ctrl, rest=rest, torque_limit=torque_limit, dt=dt)
        self.speed, self.accel_time, self.jerk_time = (
            float(speed),
            float(accel_time),
            float(jerk_time),
        )
        self.lead, self.magnets = float(lead), float(magnets)
        ref = reference_design(
            dt, speed=speed, accel_time=accel_time, jerk_time=jerk_time, lead=lead, magnets=magnets
        )
        _, Bu, Bw, _ = augmented_plant(dt, delay)
        K3 = lqr_discrete(dt)[:, 1:]
        ng = ref["Fg"].shape[0]
        E = ref["U"] - K3 @ ref["X"]  # e_k = u_ff,k − K x_ref,k on [g, c]
        mats = {
            "Eg": E[:, :ng],
            "Ec": E[:, ng:],
            "Wg": ref["W"][:, :ng],
            "Wc": ref["W"][:, ng:],
            "Bu": Bu,
            "Bw": Bw,
            "coil": ref["Fg"][ng - 2 :, ng - 2 :],
            "Wng": ref["Wn"][:, :ng],
            "Wnc": ref["Wn"][:, ng:],
        }
        defaults = (speed, accel_time, jerk_time, lead, magnets, delay) == (
            TRACK_SPEED, TRACK_ACCEL_TIME, TRACK_JERK_TIME, TRACK_LEAD, TRACK_MAGNETS, DESIGN_DELAY
        )  # fmt: skip
        if defaults:  # the committed bits (baselines.designs), checked
            mats = frozen(self.name, dt, mats)
        self._Fg = ref["Fg"].copy()
        self._Fg[ng - 2 :, ng - 2 :] = mats["coil"]
        self._Gg = ref["Gg"]
        self._m = mats
        self.plan = ref
        self.g = np.zeros((0, ng))

    def reset(self) -> None:
        super().reset()
        self.g = np.zeros((0, self._Fg.shape[0]))

    def reference(self, command: np.ndarray) -> dict[str, np.ndarray]:
        """The plan of a command history ``command`` (K,) from rest: ``x_ref`` (K, 3) on
        ``[θ̇1, θ2, θ̇2]``, ``u_ff`` (K,) N·m and ``w`` (K,) rad, step by step."""
        p = self.plan
        g = np.zeros(self._Fg.shape[0])
        xs, us, ws = [], [], []
        for c in np.clip(np.asarray(command, dtype=np.float64), -1.0, 1.0):
            z = np.append(g, c)
            xs.append(p["X"] @ z)
            us.append(float((p["U"] @ z)[0]))
            ws.append(float((p["W"] @ z)[0]))
            g = p["Fg"] @ g + p["Gg"][:, 0] * c
        return {"x_ref": np.array(xs), "u_ff": np.array(us), "w": np.array(ws)}

    def command_path(self) -> CommandPath:
        """The linear path from the command c to the torque (what
        :func:`baselines.loop.command_response` closes around the plant).

        States ``[ξ, g]``: the ``lqg`` filter's, then the reference generator's (at rest at
        the start of an episode). The magnets' pull on the plant is the nominal tilt of the
        coil model (driven two steps late, a 20 ms approximation of the coils), whether the
        plan counts on it or not.
        """
        m, r = self._m, self.realization
        nc, ng = r.order, self._Fg.shape[0]
        Ac = np.zeros((nc + ng, nc + ng))
        Ac[:nc, :nc] = r.Ac
        Ac[:nc, nc:] = m["Bu"] @ m["Eg"] + m["Bw"] @ m["Wg"]
        Ac[nc:, nc:] = self._Fg
        Bc = np.vstack([r.Bc, np.zeros((ng, r.Bc.shape[1]))])
        Cc = np.hstack([r.Cc, m["Eg"]])
        ctrl = DiscreteController(Ac, Bc, Cc, r.Dc, r.dt, self.name)
        Bcmd = np.vstack([m["Bu"] @ m["Ec"] + m["Bw"] @ m["Wc"], self._Gg])
        Cw = np.hstack([np.zeros((1, nc)), m["Wng"]])
        return CommandPath(ctrl, Bcmd, m["Ec"], Cw, m["Wnc"])

    def _start_rows(self, obs: np.ndarray, rows: np.ndarray) -> None:
        super()._start_rows(obs, rows)
        if self.g.shape[0] != obs.shape[0]:
            self.g = np.zeros((obs.shape[0], self._Fg.shape[0]))
        self.g[rows] = 0.0

    def _torque(self, obs: np.ndarray) -> np.ndarray:
        m, r = self._m, self.realization
        c = np.clip(obs[:, 4], -1.0, 1.0)[:, None]
        e = row_products(self.g, m["Eg"]) + c * m["Ec"][0]
        w = row_products(self.g, m["Wg"]) + c * m["Wc"][0]
        o = obs[:, :4]
        u = row_products(self.xi, r.Cc) + row_products(o, r.Dc) + e
        self.xi = (
            row_products(self.xi, r.Ac)
            + row_products(o, r.Bc)
            + e * m["Bu"][:, 0]
            + w * m["Bw"][:, 0]
        )
        self.g = self._advance(self.g, c[:, 0])
        return u[:, 0]

    def _advance(self, g: np.ndarray, c: np.ndarray) -> np.ndarray:
        """``g_{k+1} = Fg g_k + Gg c_k`` by rows, without the shift's zeros: the command
        history moves one place and the coil model steps on ``c_{k−2}``."""
        n = g.shape[1] - 2
        coil = self._Fg[n:, n:], self._Fg[n:, COIL_LAG - 1]
        out = np.empty_like(g)
        out[:, 0] = c
        out[:, 1:n] = g[:, : n - 1]
        out[:, n:] = row_products(g[:, n:], coil[0]) + g[:, COIL_LAG - 1 : COIL_LAG] * coil[1]
        return out
