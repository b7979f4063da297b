"""The linear closed loop the environment runs, and its certificate (``furuta certify``).

Any *linear* controller, given as a discrete state-space realization from the measured
observation to the motor torque (:class:`DiscreteController`), is closed around the
linearization of the env's plant at upright, exactly as :mod:`furuta_gym.batch` runs it:

1. **Plant.** ``x = [θ1, θ̇1, θ2, θ̇2]``: the reduced model (10) of the env's nominal
   parameters (:func:`furuta_gym.linear.reduced_model`) with the disk angle θ1 added
   (``dθ1/dt = θ̇1``), discretized exactly at the control period Δt with the torque u and the
   perturbation ω = [w, ẇ] of (10) held over the period (zero-order hold, as the kernel holds
   the action).
2. **Measurement.** The encoders read ``y_k = [θ1, θ2]`` after each step; the controller sees
   ``m_k = y_{k−d}``, ``d = measurement_delay`` (d pairs of delay states).
3. **Velocity filter** (:mod:`furuta_gym.sensors`), as the kernel updates it:
   ``v_k = a v_{k−1} + (1 − a)/Δt · (m_k − m_{k−1})``, ``a = exp(−ω_f Δt)``; its states are
   ``v_{k−1}`` and ``m_{k−1}``. With ``privileged=True`` the observation is the true state
   instead (no filter, no delay), as in the env.
4. **Controller.** ``o_k = [θ1, θ2, θ̇1, θ̇2]`` measured (the first four entries of the
   observation), ``u_k = Cc ξ_k + Dc o_k``, ``ξ_{k+1} = Ac ξ_k + Bc o_k``. The command
   entry is held at 0 (the operator's outer loop is not part of the certificate).

Left out, on purpose: encoder **quantization** (a nonlinearity; it makes the env's loop
settle into a limit cycle of a few counts), noise, the torque limit (saturation), the
parameter ranges (the nominal plant is certified) and the magnets' dependence on θ2.

The free disk angle
-------------------
The plant does not depend on θ1. When the controller does not react to a constant θ1 either
(every baseline: (16) sees θ1 through a high-pass, (15) and LQR not at all), shifting θ1 and
everything that copies it is an equilibrium: the loop has an eigenvalue 1 whose eigenvector
moves only the disk. That mode is the navigation itself ("the controller needs to release the
load disk position", section 2); it is invisible in z and the pendulum does not feel it. The
certificate removes it (an orthogonal change of basis whose first vector is that
eigenvector) and states ``free_disk_mode = True``; stability is that of the rest. A controller
that does react to θ1 (a learned policy with ``∂u/∂θ1 ≠ 0``) keeps that mode in the loop.

Certificate
-----------
* ``stable``, ``spectral_radius``, ``poles``: eigenvalues of the discrete closed loop (z-plane).
* ``hinf_norm``: ``‖T_zω‖∞`` from ω = [w, ẇ] (the magnets, (10)) to the paper's
  ``z = [0.1 θ̇1, 0.1 θ2, 0.1 θ̇2, u]`` (11) on the true state, by
  :func:`baselines.norms.hinf_norm_discrete`. At a fast control rate and with the true state
  observed it tends to the continuous-time norm of (10)-(11) (2.90 for the paper's K).
* Margins at the plant input, loop broken at u, ``L = −(u_out/u_in)``: ``gain_margin_db``
  (the smaller of the upward and downward margins; the open loop is unstable, so both
  exist), ``phase_margin_deg``, the balanced disk margin ``disk_margin`` = α with
  ``α = 2/‖S − T‖∞`` (Seiler, Packard & Gahinet, 2020), computed exactly as an H∞ norm.
* ``delay_margin_steps``: the smallest number of whole control steps of measurement delay,
  added to the env's, that makes the loop unstable (by eigenvalues); ``delay_margin_s``: the
  smallest extra loop delay, in seconds, from the frequency response
  (``min over gain crossovers ω_c of (∠L(ω_c) + π mod 2π)/ω_c``). A delay on both encoders
  is a delay at the single plant input, so the two agree: ``delay_margin_steps`` is the first
  whole step beyond ``delay_margin_s``.
* ``equilibrium_torque``: the policy's output at the upright, zero-command observation (N·m),
  supplied by the caller (0 for a linear baseline).
* ``command_response``: for a controller that uses the command (``lqg-track``, given as a
  :class:`CommandPath`), the loop from a held command c = 1 to the disk velocity θ̇1
  (:func:`command_response`): its DC gain (rad/s per unit command), and the step response's
  rise time, overshoot, settling time and largest |θ2|. The feedback loop, hence every other
  entry, is the controller's without the command.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import expm

from baselines._checks import as_matrix
from baselines.norms import hinf_norm_discrete
from baselines.paper import PAPER_C1, PAPER_D12
from furuta_gym.config import FurutaConfig
from furuta_gym.linear import reduced_model

__all__ = [
    "CommandPath",
    "CommandResponse",
    "DiscreteController",
    "Loop",
    "LoopCertificate",
    "build_loop",
    "certify_loop",
    "command_response",
    "plant_model",
    "zoh",
]

#: Entries of the observation the controller reads: [θ1, θ2, θ̇1, θ̇2].
OBS_IN = 4

#: Largest extra delay (steps) searched for the delay margin.
MAX_DELAY_STEPS = 60

_NEUTRAL_TOL = 1e-9


@dataclass(frozen=True)
class DiscreteController:
    """A linear controller at the control period: measured observation -> torque (N·m).

    ``u_k = Cc ξ_k + Dc o_k``, ``ξ_{k+1} = Ac ξ_k + Bc o_k`` with ``o_k = [θ1, θ2, θ̇1, θ̇2]``
    (rad, rad, rad/s, rad/s), the first four entries of the env's observation.

    Parameters
    ----------
    Ac, Bc, Cc, Dc : ndarray
        Shapes (nc, nc), (nc, 4), (1, nc), (1, 4); nc may be 0 (a static gain).
    dt : float
        The control period it was built for, s.
    name : str
        For reports.
    """

    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    dt: float
    name: str = "controller"

    def __post_init__(self) -> None:
        Dc = as_matrix(self.Dc, "Dc", (1, OBS_IN))
        Ac = np.asarray(self.Ac, dtype=np.float64)
        nc = 0 if Ac.size == 0 else Ac.shape[0]
        Ac = np.zeros((0, 0)) if nc == 0 else as_matrix(Ac, "Ac", (nc, nc))
        Bc = np.zeros((0, OBS_IN)) if nc == 0 else as_matrix(self.Bc, "Bc", (nc, OBS_IN))
        Cc = np.zeros((1, 0)) if nc == 0 else as_matrix(self.Cc, "Cc", (1, nc))
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {self.dt!r}")
        for name, value in (("Ac", Ac), ("Bc", Bc), ("Cc", Cc), ("Dc", Dc)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def order(self) -> int:
        """Number of internal states nc."""
        return self.Ac.shape[0]

    @classmethod
    def static(cls, gain: Any, dt: float, name: str = "controller") -> DiscreteController:
        """A memoryless ``u = gain · [θ1, θ2, θ̇1, θ̇2]`` (N·m per rad, rad/s)."""
        return cls(np.zeros((0, 0)), np.zeros((0, OBS_IN)), np.zeros((1, 0)), gain, dt, name)

    def torque(self, xi: np.ndarray, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step: ``(u_k, ξ_{k+1})`` for state ``xi`` (nc,) and observation ``obs`` (≥ 4,)."""
        o = np.asarray(obs, dtype=np.float64)[:OBS_IN]
        return self.Cc @ xi + self.Dc @ o, self.Ac @ xi + self.Bc @ o


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization ``(e^{AΔt}, ∫₀^Δt e^{As} ds B)``."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def plant_model(
    config: FurutaConfig, model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous (A, B2, B1) on ``x = [θ1, θ̇1, θ2, θ̇2]``: (10) with θ1 added.

    ``model`` is (A, B1, B2) of (10) on ``[θ̇1, θ2, θ̇2]``; default the linearization of the
    env's nominal parameters, ``reduced_model(config.params)``.
    """
    A, B1, B2 = reduced_model(config.params) if model is None else model
    A4 = np.zeros((4, 4))
    A4[0, 1] = 1.0
    rows = [1, 2, 3]
    A4[np.ix_(rows, rows)] = A
    Bu = np.zeros((4, 1))
    Bu[rows] = np.asarray(B2, dtype=np.float64).reshape(3, 1)
    Bw = np.zeros((4, np.shape(B1)[1]))
    Bw[rows] = B1
    return A4, Bu, Bw


@dataclass(frozen=True)
class Loop:
    """The discrete loop, open at the plant input: ``X_{k+1} = A X + Bu u_in + Bw ω``.

    ``u_out = Cu X`` is the controller's torque (closed loop: ``u_in = u_out``) and the paper's
    performance output is ``z = Cz X + Dzu u_in``. ``labels`` names the states.
    """

    A: np.ndarray
    Bu: np.ndarray
    Bw: np.ndarray
    Cu: np.ndarray
    Cz: np.ndarray
    Dzu: np.ndarray
    labels: tuple[str, ...]
    shift: np.ndarray | None = field(default=None)
    dt: float = 0.01
    delay: int = 0

    @property
    def closed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Closed loop (A + Bu Cu, Bw, Cz + Dzu Cu): ω -> z."""
        return self.A + self.Bu @ self.Cu, self.Bw, self.Cz + self.Dzu @ self.Cu

    def reduced(self) -> Loop:
        """The loop without the free-disk mode (see the module notes), or itself."""
        if self.shift is None:
            return self
        e = self.shift / np.linalg.norm(self.shift)
        Q, _ = np.linalg.qr(np.column_stack([e, np.eye(e.size)]))
        Q = Q[:, : e.size]
        if Q[:, 0] @ e < 0:
            Q[:, 0] = -Q[:, 0]
        T = Q[:, 1:]
        return Loop(
            T.T @ self.A @ T,
            T.T @ self.Bu,
            T.T @ self.Bw,
            self.Cu @ T,
            self.Cz @ T,
            self.Dzu,
            tuple(f"q{i}" for i in range(T.shape[1])),
            None,
            self.dt,
            self.delay,
        )


def build_loop(
    config: FurutaConfig,
    controller: DiscreteController,
    *,
    delay: int | None = None,
    model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Loop:
    """The loop of the env ``config`` under ``controller`` (see the module notes).

    Parameters
    ----------
    config : FurutaConfig
        The env's options: parameters, control rate, velocity cutoff, measurement delay,
        privileged observation.
    controller : DiscreteController
        Built for the env's control period (checked).
    delay : int, optional
        Measurement delay in steps; default the env's ``measurement_delay``.
    model : (A, B1, B2), optional
        Plant matrices of (10) to use instead of the env's (for example the published ones).

    Raises
    ------
    ValueError
        If the controller's period differs from the env's, or the delay is negative.
    """
    if not isinstance(config, FurutaConfig):
        raise TypeError(f"config must be a FurutaConfig, got {type(config).__name__}")
    dt = config.dt
    if not math.isclose(controller.dt, dt, rel_tol=1e-9):
        raise ValueError(
            f"the controller was built for Δt = {controller.dt} s, the env runs at {dt} s"
        )
    sensors = config.sensors
    d = sensors.delay if delay is None else int(delay)
    if d < 0:
        raise ValueError(f"delay must be >= 0 steps, got {delay!r}")
    privileged = sensors.privileged
    if privileged:
        d = 0
    A4, Bu4, Bw4 = plant_model(config, model)
    Phi, G = zoh(A4, np.hstack([Bu4, Bw4]), dt)
    Gu, Gw = G[:, :1], G[:, 1:]
    nc = controller.order
    nf = 0 if privileged else 4  # v_{k-1}, m_{k-1}
    n = 4 + 2 * d + nf + nc
    i_s, i_v = 4, 4 + 2 * d
    i_m, i_c = i_v + 2, i_v + nf
    labels = ["θ1", "θ̇1", "θ2", "θ̇2"]
    labels += [f"{a}[k-{j}]" for j in range(1, d + 1) for a in ("y1", "y2")]
    labels += ["v1[k-1]", "v2[k-1]", "m1[k-1]", "m2[k-1]"][:nf]
    labels += [f"ξ{j}" for j in range(nc)]
    E = np.eye(n)
    Cy = np.zeros((2, n))  # the encoders' reading of the current state
    Cy[0, 0] = Cy[1, 2] = 1.0
    A = np.zeros((n, n))
    A[:4, :4] = Phi
    if privileged:
        Mo = E[[0, 2, 1, 3]]  # [θ1, θ2, θ̇1, θ̇2] of the true state
    else:
        Cm = Cy if d == 0 else E[i_s + 2 * (d - 1) : i_s + 2 * d]
        a = sensors.filter_pole(dt)
        Cv = a * E[i_v : i_v + 2] + (1.0 - a) / dt * (Cm - E[i_m : i_m + 2])
        Mo = np.vstack([Cm, Cv])
        if d:
            A[i_s : i_s + 2] = Cy
            for j in range(1, d):
                A[i_s + 2 * j : i_s + 2 * j + 2] = E[i_s + 2 * (j - 1) : i_s + 2 * j]
        A[i_v : i_v + 2] = Cv
        A[i_m : i_m + 2] = Cm
    Cu = controller.Dc @ Mo
    if nc:
        Cu = Cu + controller.Cc @ E[i_c:]
        A[i_c:] = controller.Bc @ Mo + controller.Ac @ E[i_c:]
    Bu = np.zeros((n, 1))
    Bu[:4] = Gu
    Bw = np.zeros((n, Gw.shape[1]))
    Bw[:4] = Gw
    Cz = PAPER_C1 @ E[1:4]  # z on the reduced state [θ̇1, θ2, θ̇2]
    Dzu = PAPER_D12.copy()

    # The free-disk shift: θ1 and its copies +1, the controller at its steady state.
    shift = np.zeros(n)
    shift[0] = 1.0
    if not privileged:
        shift[i_s : i_s + 2 * d : 2] = 1.0
        shift[i_m] = 1.0
    o1 = np.zeros(OBS_IN)
    o1[0] = 1.0
    ok = True
    if nc:
        try:
            shift[i_c:] = np.linalg.solve(np.eye(nc) - controller.Ac, controller.Bc @ o1)
        except np.linalg.LinAlgError:
            ok = False
    Acl = A + Bu @ Cu
    scale = max(1.0, float(np.abs(Acl).max()))
    free_disk: np.ndarray | None = shift
    if not ok or np.max(np.abs(Acl @ shift - shift)) > _NEUTRAL_TOL * scale * np.abs(shift).max():
        free_disk = None
    return Loop(A, Bu, Bw, Cu, Cz, Dzu, tuple(labels), free_disk, dt, d)


@dataclass(frozen=True)
class LoopCertificate:
    """The linear certificate of a controller in an env's loop (see the module notes)."""

    policy: str
    stable: bool
    spectral_radius: float
    poles: list[list[float]]
    hinf_norm: float | None
    gain_margin_db: float | None
    gain_margin_up_db: float | None
    gain_margin_down_db: float | None
    phase_margin_deg: float | None
    disk_margin: float | None
    delay_margin_steps: int | None
    delay_margin_s: float | None
    equilibrium_torque: float
    free_disk_mode: bool
    spectral_radius_by_delay: list[float]
    dt: float
    delay: int
    order: int
    notes: list[str]
    #: the command-to-disk-velocity loop (:class:`CommandResponse` as a dict) of a policy that
    #: uses the command (``lqg-track``); None for the others
    command_response: dict[str, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (inf as None)."""
        out = {}
        for k, v in self.__dict__.items():
            out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
        return out


def _rho(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def _loop_gain(loop: Loop, theta: np.ndarray) -> np.ndarray:
    """``L(e^{jθ}) = −Cu (zI − A)⁻¹ Bu`` at the normalized frequencies θ (rad/sample)."""
    n = loop.A.shape[0]
    z = np.exp(1j * np.asarray(theta, dtype=np.float64))
    lam, V = np.linalg.eig(loop.A)
    if np.linalg.cond(V) < 1e8:  # diagonalizable: one division per mode and frequency
        left = (loop.Cu @ V)[0]
        right = np.linalg.solve(V, loop.Bu.astype(complex))[:, 0]
        return -((left * right)[None, :] / (z[:, None] - lam[None, :])).sum(axis=1)
    lhs = z[:, None, None] * np.eye(n)[None] - loop.A[None]
    rhs = np.broadcast_to(loop.Bu.astype(complex), (z.size, n, 1))
    return -(loop.Cu[None] @ np.linalg.solve(lhs, rhs))[:, 0, 0]


def _refine(f, lo: float, hi: float) -> float:
    from scipy.optimize import brentq

    try:
        return float(brentq(f, lo, hi, xtol=1e-13, rtol=1e-12))
    except ValueError:
        return 0.5 * (lo + hi)


def _margins(red: Loop) -> dict[str, float | None]:
    """Gain, phase and delay margins of a stable reduced loop, at the plant input."""
    dt = red.dt
    theta = np.geomspace(1e-6, math.pi, 20000)
    L = _loop_gain(red, theta)

    def gain_at(t: float) -> complex:
        return complex(_loop_gain(red, np.array([t]))[0])

    # Gain margins: the closed loop with u_in = k·u_out loses stability where 1 + k L = 0.
    cand = []
    im = L.imag
    for i in np.flatnonzero(np.sign(im[:-1]) != np.sign(im[1:])):
        t = _refine(lambda s: gain_at(s).imag, theta[i], theta[i + 1])
        val = gain_at(t)
        if val.real < 0:
            cand.append(-1.0 / val.real)
    for t in (theta[0], math.pi):
        val = gain_at(t)
        if val.real < 0 and abs(val.imag) <= 1e-9 * max(1.0, abs(val)):
            cand.append(-1.0 / val.real)
    A_of = lambda k: red.A + k * red.Bu @ red.Cu  # noqa: E731
    up = down = math.inf
    for k in sorted(c for c in cand if c > 1.0):
        if _rho(A_of(k * (1 + 1e-6))) >= 1.0:
            up = k
            break
    for k in sorted((c for c in cand if c < 1.0), reverse=True):
        if _rho(A_of(k * (1 - 1e-6))) >= 1.0:
            down = 1.0 / k
            break
    # Phase and delay margins at the gain crossovers |L| = 1.
    mag = np.abs(L) - 1.0
    pm, tau = math.inf, math.inf
    for i in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        t = _refine(lambda s: abs(gain_at(s)) - 1.0, theta[i], theta[i + 1])
        phase = math.atan2(gain_at(t).imag, gain_at(t).real)
        lag = (phase + math.pi) % (2 * math.pi)  # extra phase lag that reaches −1
        signed = (phase + math.pi + math.pi) % (2 * math.pi) - math.pi
        if abs(signed) < abs(pm):
            pm = signed
        tau = min(tau, lag / (t / dt))
    db = lambda g: 20.0 * math.log10(g) if math.isfinite(g) else math.inf  # noqa: E731
    return {
        "gain_margin_db": min(db(up), db(down)),
        "gain_margin_up_db": db(up),
        "gain_margin_down_db": db(down),
        "phase_margin_deg": math.degrees(pm) if math.isfinite(pm) else math.inf,
        "delay_margin_s": tau,
    }


def certify_loop(
    config: FurutaConfig,
    controller: DiscreteController,
    *,
    equilibrium_torque: float = 0.0,
    model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    max_delay: int = MAX_DELAY_STEPS,
    delays_listed: int = 4,
) -> LoopCertificate:
    """The certificate of ``controller`` in the loop of the env ``config``.

    Parameters
    ----------
    config : FurutaConfig
        The env's options (see :func:`build_loop`).
    controller : DiscreteController
        The policy's linear realization at the env's control period.
    equilibrium_torque : float
        The policy's torque at the upright, zero-command observation (N·m); reported.
    model : (A, B1, B2), optional
        Plant matrices of (10) to use instead of the env's.
    max_delay : int
        Extra delay steps searched for ``delay_margin_steps`` (None if none destabilizes).
    delays_listed : int
        ``spectral_radius_by_delay`` lists the total delays 0..delays_listed.

    Returns
    -------
    LoopCertificate
    """
    loop = build_loop(config, controller, model=model)
    red = loop.reduced()
    Acl, Bcl, Ccl = red.closed
    poles = np.linalg.eigvals(Acl)
    poles = poles[np.argsort(-np.abs(poles), kind="stable")]
    rho = float(np.max(np.abs(poles))) if poles.size else 0.0
    stable = rho < 1.0
    notes = [
        "linearized at upright; encoder quantization, noise, the torque limit and parameter "
        "ranges left out",
        "ω = [w, ẇ] of (10) held over each period; z = [0.1 θ̇1, 0.1 θ2, 0.1 θ̇2, u] of (11)",
    ]
    if loop.shift is not None:
        notes.append("the free disk angle (an eigenvalue 1 that only moves θ1) is factored out")

    def rho_at(total: int) -> float:
        r = build_loop(config, controller, delay=total, model=model).reduced()
        return _rho(r.closed[0])

    privileged = config.sensors.privileged
    by_delay = [rho if (t == loop.delay) else rho_at(t) for t in range(delays_listed + 1)]
    if privileged:
        notes.append("privileged observation: the env applies no measurement delay")
        by_delay = [rho] * (delays_listed + 1)
    hinf = gm = gmu = gmd = pm = disk = dms = None
    dm_steps: int | None = 0
    if stable:
        hinf = hinf_norm_discrete(Acl, Bcl, Ccl, red.Dzu @ np.zeros((1, Bcl.shape[1])))
        # Balanced disk margin: ‖S − T‖∞ = ‖2S − 1‖∞, S from an input r added at the plant.
        s_t = hinf_norm_discrete(Acl, red.Bu, 2.0 * red.Cu, np.ones((1, 1)))
        disk = 2.0 / s_t if s_t > 0 else math.inf
        m = _margins(red)
        gm, gmu, gmd = m["gain_margin_db"], m["gain_margin_up_db"], m["gain_margin_down_db"]
        pm, dms = m["phase_margin_deg"], m["delay_margin_s"]
        dm_steps = None
        if not privileged:
            for extra in range(1, max_delay + 1):
                t = loop.delay + extra
                r = by_delay[t] if t < len(by_delay) else rho_at(t)
                if r >= 1.0:
                    dm_steps = extra
                    break
        else:
            notes.append("delay_margin_steps not computed: privileged observation")
    return LoopCertificate(
        policy=controller.name,
        stable=bool(stable),
        spectral_radius=rho,
        poles=[[float(p.real), float(p.imag)] for p in poles],
        hinf_norm=hinf,
        gain_margin_db=gm,
        gain_margin_up_db=gmu,
        gain_margin_down_db=gmd,
        phase_margin_deg=pm,
        disk_margin=disk,
        delay_margin_steps=dm_steps,
        delay_margin_s=dms,
        equilibrium_torque=float(equilibrium_torque),
        free_disk_mode=loop.shift is not None,
        spectral_radius_by_delay=by_delay,
        dt=loop.dt,
        delay=loop.delay,
        order=controller.order,
        notes=notes,
    )


@dataclass(frozen=True)
class CommandPath:
    """A linear controller with the command as a second input (``lqg-track``).

    ``u_k = Cc ξ_k + Dc o_k + Dcmd c_k``, ``ξ_{k+1} = Ac ξ_k + Bc o_k + Bcmd c_k``, with
    ``(Ac, Bc, Cc, Dc)`` the :class:`DiscreteController` ``controller`` and ``c`` the command.

    Parameters
    ----------
    controller : DiscreteController
        The controller from the measured observation (its states include the command's).
    Bcmd, Dcmd : ndarray
        Shapes (nc, 1) and (1, 1): the command's entry, N·m per unit command for Dcmd.
    Cw, Dw : ndarray, optional
        Shapes (1, nc) and (1, 1): the magnets' nominal tilt the command puts on the plant,
        ``w_k = Cw ξ_k + Dw c_k`` (rad; default none), fed into the plant's w channel of (10)
        by :func:`command_response`.
    """

    controller: DiscreteController
    Bcmd: np.ndarray
    Dcmd: np.ndarray
    Cw: np.ndarray | None = None
    Dw: np.ndarray | None = None

    def __post_init__(self) -> None:
        nc = self.controller.order
        object.__setattr__(self, "Bcmd", as_matrix(self.Bcmd, "Bcmd", (nc, 1)))
        object.__setattr__(self, "Dcmd", as_matrix(self.Dcmd, "Dcmd", (1, 1)))
        Cw = np.zeros((1, nc)) if self.Cw is None else as_matrix(self.Cw, "Cw", (1, nc))
        Dw = np.zeros((1, 1)) if self.Dw is None else as_matrix(self.Dw, "Dw", (1, 1))
        object.__setattr__(self, "Cw", Cw)
        object.__setattr__(self, "Dw", Dw)


@dataclass(frozen=True)
class CommandResponse:
    """The linear loop from a held command c = 1 to the disk velocity θ̇1.

    ``dc_gain`` is the steady θ̇1 per unit command (rad/s); the step response of the true θ̇1
    to c stepping 0 → 1 at k = 0 gives ``rise_time_s`` (10 % to 90 % of the DC gain),
    ``overshoot`` (peak over DC gain, minus 1; 0 if none) and ``settling_time_s`` (last time
    outside ±5 % of the DC gain). ``step`` lists θ̇1 every ``step_every`` steps.
    """

    dc_gain: float
    rise_time_s: float | None
    overshoot: float
    settling_time_s: float | None
    peak_theta2: float
    step: list[float]
    step_every: int

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict (inf as None)."""
        return {
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in self.__dict__.items()
        }


def command_response(
    config: FurutaConfig,
    path: CommandPath,
    *,
    model: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    seconds: float = 5.0,
    step_every: int = 10,
) -> CommandResponse:
    """The command-to-disk-velocity loop of ``path`` in the env ``config``'s loop.

    The loop of :func:`build_loop` (nominal plant, the env's delay and velocity filter) with the
    command entering the controller through ``(Bcmd, Dcmd)`` and, when the path models them,
    the plant through the magnets' nominal tilt ``(Cw, Dw)``; the free disk angle is factored
    out as in :func:`certify_loop` (θ̇1 does not see it). ``peak_theta2`` is the largest |θ2|
    of the step response, rad per unit command.

    Raises
    ------
    ValueError
        If the loop is unstable (no steady state to report).
    """
    loop = build_loop(config, path.controller, model=model)
    n, nc = loop.A.shape[0], path.controller.order
    G = loop.Bu @ path.Dcmd + loop.Bw[:, :1] @ path.Dw  # the torque and the magnets' pull
    G[n - nc :] += path.Bcmd
    A = loop.A.copy()
    A[:, n - nc :] += loop.Bw[:, :1] @ path.Cw
    out = np.zeros((2, n))
    out[0, 1] = out[1, 2] = 1.0  # θ̇1, θ2
    red = dataclasses.replace(loop, A=A, Bw=G, Cz=out, Dzu=np.zeros((2, 1))).reduced()
    Acl, Gr, Cr = red.closed
    if _rho(Acl) >= 1.0:
        raise ValueError(f"the loop of {path.controller.name} is unstable: no command response")
    dc = float((Cr @ np.linalg.solve(np.eye(Acl.shape[0]) - Acl, Gr))[0, 0])
    steps = max(2, round(seconds / loop.dt))
    x = np.zeros(Acl.shape[0])
    y = np.zeros((steps, 2))
    for k in range(steps):
        x = Acl @ x + Gr[:, 0]
        y[k] = Cr @ x
    v = y[:, 0]
    t = loop.dt * np.arange(1, steps + 1)
    rise: float | None = None
    if dc != 0.0:
        s = v / dc
        hi, lo = np.flatnonzero(s >= 0.9), np.flatnonzero(s >= 0.1)
        rise = float(t[hi[0]] - t[lo[0]]) if hi.size and lo.size else None
        outside = np.flatnonzero(np.abs(s - 1.0) > 0.05)
        settle: float | None = float(t[outside[-1]]) if outside.size else 0.0
        if outside.size and outside[-1] == steps - 1:
            settle = None
        overshoot = max(0.0, float(np.max(s)) - 1.0)
    else:
        settle, overshoot = None, 0.0
    return CommandResponse(
        dc_gain=dc,
        rise_time_s=rise,
        overshoot=overshoot,
        settling_time_s=settle,
        peak_theta2=float(np.max(np.abs(y[:, 1]))),
        step=[float(x) for x in v[step_every - 1 :: step_every]],
        step_every=step_every,
    )
