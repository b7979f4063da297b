"""``hinf-delay``: discrete-time H∞ state feedback on an estimate of the state, designed at
one nominal measurement delay and certified over a delay range afterwards (issue 23; the
paper's section 7 names "multiple time-varying delays" as future work).

Design (pure numpy/scipy; every step has a unique answer, so it does not depend on a
solver's path or the BLAS kernel):

1. **Plant.** (10) on ``x = [θ̇1, θ2, θ̇2]`` with the published matrices, discretized exactly
   at the control period Δt (zero-order hold of the torque u and of ω = [w, ẇ], the magnets'
   perturbation of (10)): ``x⁺ = Φ x + Γw ω + Γu u``.
2. **Performance output.** ``z = [q1 θ̇1, q2 θ2, q3 θ̇2, ρ u]``: the paper's z (11) is
   ``q = (0.1, 0.1, 0.1)``, ρ = 1. The shipped design halves the disk-velocity weight,
   ``q1 = 0.05`` (:data:`DISK_WEIGHT`): rejecting the magnets with a θ̇1 penalty also rejects
   the navigation, which *is* a disk velocity (section 2; issue 23). q1 is not 0: the disk
   velocity is then an unweighted, barely damped mode and the pendulum drifts (on the
   operator validation episodes a previous LMI design with q1 = 0 tracked 146° and fell).
3. **H∞ state feedback** at the level γ: the stabilizing solution X ⪰ 0 of the discrete
   game Riccati equation (scipy's ``solve_discrete_are`` with the indefinite weight
   ``R = diag(−γ² I, ρ²)`` on ``[ω, u]``), with ``γ² I − Γwᵀ X Γw ≻ 0``; the saddle point
   of the one-step game gives ``u = K x`` (its u-rows; they do not depend on ω: Başar &
   Bernhard, *H∞-Optimal Control and Related Minimax Design Problems*, 1995, ch. 3;
   Green & Limebeer, *Linear Robust Control*, 1995, sec. 8.3). The best level γ_min is found
   by bisection on that test (:func:`optimal_level`); the shipped design fixes
   γ = :data:`DELAY_GAMMA` ≈ 1.5 γ_min (γ_min = 0.75636 for the shipped weights). A gain
   closer to γ_min is stiffer and loses delay margin; farther, it tends to the discrete LQR
   of z (``lqg``'s gain for the paper's weights).
4. **Estimator.** ``lqg``'s steady-state Kalman filter on the delay-augmented plant
   (:func:`baselines.lqg.lqg_design`), designed for the nominal delay (``nominal``,
   default 2 steps, 20 ms, like ``lqg``), reading the measured angles only; ``u = K x̂``.
   Like every classical design, it is never told the episode's delay.

Acceptance (independent checks, no solver status trusted):

* the state-feedback closed loop ``Φ + Γu K`` is Schur stable and its ‖T_zω‖∞, measured by
  :func:`baselines.norms.hinf_norm_discrete` (a Hamiltonian test), is at most γ: this is the
  H∞ certificate of the gain;
* the output-feedback loop (plant, filter and gain, the env's loop of :mod:`baselines.loop`
  on the published matrices) is checked at every delay of the range ``delays`` (default
  0-4 steps): spectral radius < 1 with a finite ‖T_zω‖∞ (the design's z), reported per
  delay. The estimator is not part of the H∞ certificate: the output-feedback norms are
  measured, not bounded by γ.

Before issue 23 this module solved Scherer's output-feedback LMI for all delay vertices in
one design plant. The solution was one point of a wide feasible set (the controller differed
by 4e-3 between OpenBLAS kernels), the disk mode had ρ 0.9928 and the policy tracked the
operator 3× worse than ``lqg``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_are

from baselines.controllers import StateSpaceController, frozen_realization
from baselines.hinf import SynthesisError
from baselines.loop import DiscreteController, build_loop, zoh
from baselines.lqg import QUANTIZATION_STD, lqg_design
from baselines.norms import hinf_norm_discrete
from furuta_gym.linear import published_model

__all__ = [
    "DEFAULT_DESIGN",
    "DELAY_GAMMA",
    "DISK_WEIGHT",
    "DelayDesign",
    "DelayResult",
    "HInfDelayController",
    "design_plant",
    "optimal_level",
    "riccati_gain",
    "synthesize_delay",
]

#: The θ̇1 weight of the shipped z (the paper's is 0.1), rad/s → z.
DISK_WEIGHT = 0.05

#: Relative allowance on the measured ‖T_zω‖∞ ≤ γ (rounding of the gain and the norm).
NORM_RTOL = 1e-6


@dataclass(frozen=True)
class DelayDesign:
    """The options of :func:`synthesize_delay`.

    Parameters
    ----------
    nominal : int
        Delay the estimator is designed for, steps.
    delays : (int, int)
        The range certified afterwards, steps (both ends included).
    disk_weight, angle_weight, rate_weight : float
        Weights of θ̇1 (1/(rad/s)), θ2 (1/rad) and θ̇2 (1/(rad/s)) in z.
    rho : float
        Weight of the torque in z, 1/(N·m) (1 in the paper's (11)).
    noise_std : float
        Reading noise the Kalman filter assumes on each angle, rad (default one encoder
        count over √12, ``lqg``'s).
    backoff : float
        With ``gamma=None``: the level is ``(1 + backoff)·γ_min``.
    gamma : float, optional
        A fixed level (the shipped design's :data:`DELAY_GAMMA`); None backs off from γ_min.
    """

    nominal: int = 2
    delays: tuple[int, int] = (0, 4)
    disk_weight: float = DISK_WEIGHT
    angle_weight: float = 0.1
    rate_weight: float = 0.1
    rho: float = 1.0
    noise_std: float = QUANTIZATION_STD
    backoff: float = 0.5
    gamma: float | None = None

    def __post_init__(self) -> None:
        lo, hi = self.delays
        for v in (self.nominal, lo, hi):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"delays must be whole numbers of steps >= 0, got {v!r}")
        if not lo <= hi:
            raise ValueError(f"the delay range must have low <= high, got {self.delays}")
        for label in ("disk_weight", "angle_weight", "rate_weight", "rho", "noise_std", "backoff"):
            v = getattr(self, label)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"{label} must be a positive number, got {v!r}")
            if not v > 0:
                raise ValueError(f"{label} must be positive, got {v!r}")
        g = self.gamma
        if g is not None and (isinstance(g, bool) or not (math.isfinite(g) and g > 0)):
            raise ValueError(f"gamma must be positive, got {g!r}")


#: The shipped design's fixed level: 1.5 × γ_min = 0.75636 (shipped weights, 100 Hz),
#: rounded. Chosen on the operator and Monte Carlo validation episodes (seeds 510 000 and
#: 540 000; docs/site/baselines.md, "Delay-robust designs").
DELAY_GAMMA = 1.135

DEFAULT_DESIGN = DelayDesign(gamma=DELAY_GAMMA)


@dataclass(frozen=True)
class DelayResult:
    """A certified ``hinf-delay`` controller.

    Attributes
    ----------
    controller : DiscreteController
        The controller on the env's observation (Kalman filter and gain).
    gamma : float
        The level of the state-feedback gain.
    hinf_norm : float
        ‖T_zω‖∞ of the state-feedback closed loop, measured independently (≤ gamma).
    K : ndarray, shape (1, 3)
        The H∞ state-feedback gain on ``[θ̇1, θ2, θ̇2]``, ``u = K x`` (N·m per rad/s, rad).
    nominal : int
        The estimator's design delay, steps.
    vertex_gamma : dict of int to float or None
        Per delay (0 to the range's end), the measured ‖T_zω‖∞ (the design's z) of the
        output-feedback loop; None when it is not Schur stable.
    vertex_radius : dict of int to float
        Per delay, that loop's spectral radius (< 1: stable), free disk mode factored out.
    feasible_delays : list of int
        The delays whose loop is stable with a finite ‖T_zω‖∞.
    gamma_min : float
        The best state-feedback level, by bisection (:func:`optimal_level`).
    status : str
        ``"riccati"``: the gain is the Riccati equation's, accepted by the checks.
    solve_time : float
        Wall time of the design, s.
    """

    controller: DiscreteController
    gamma: float
    hinf_norm: float
    K: np.ndarray
    nominal: int
    vertex_gamma: dict[int, float | None]
    vertex_radius: dict[int, float]
    feasible_delays: list[int]
    gamma_min: float
    status: str
    solve_time: float


def design_plant(
    dt: float, design: DelayDesign = DEFAULT_DESIGN
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Φ, Γw, Γu, C1, D12) of the design (see the module notes), on ``[θ̇1, θ2, θ̇2]``."""
    A, B1, B2 = published_model()
    Phi, G = zoh(A, np.hstack([B2, B1]), dt)
    C1 = np.vstack(
        [np.diag([design.disk_weight, design.angle_weight, design.rate_weight]), np.zeros((1, 3))]
    )
    D12 = np.array([[0.0], [0.0], [0.0], [design.rho]])
    return Phi, G[:, 1:], G[:, :1], C1, D12


def riccati_gain(plant: tuple[np.ndarray, ...], gamma: float) -> np.ndarray | None:
    """The discrete H∞ state-feedback gain (1, 3) at level ``gamma``, or None if none exists.

    ``plant`` is :func:`design_plant`'s. None when the game Riccati equation has no
    stabilizing solution X ⪰ 0 with ``γ² I − Γwᵀ X Γw ≻ 0`` (γ below γ_min).
    """
    Phi, Gw, Gu, C1, D12 = plant
    q, m = Gw.shape[1], Gu.shape[1]
    B = np.hstack([Gw, Gu])
    R = np.zeros((q + m, q + m))
    R[:q, :q] = -(gamma**2) * np.eye(q)
    R[q:, q:] = D12.T @ D12
    S = np.hstack([np.zeros((Phi.shape[0], q)), C1.T @ D12])
    try:
        X = solve_discrete_are(Phi, B, C1.T @ C1, R, s=S)
    except (np.linalg.LinAlgError, ValueError):
        return None
    X = 0.5 * (X + X.T)
    scale = max(1.0, float(np.linalg.norm(X, 2)))
    if not np.all(np.isfinite(X)) or np.min(np.linalg.eigvalsh(X)) < -1e-9 * scale:
        return None
    if np.min(np.linalg.eigvalsh(gamma**2 * np.eye(q) - Gw.T @ X @ Gw)) <= 0:
        return None
    F = -np.linalg.solve(R + B.T @ X @ B, B.T @ X @ Phi + S.T)
    K = F[q:]
    if np.max(np.abs(np.linalg.eigvals(Phi + Gu @ K))) >= 1.0:
        return None
    return K


def optimal_level(plant: tuple[np.ndarray, ...], *, rtol: float = 1e-6) -> float:
    """The infimal state-feedback level γ_min of ``plant``, by geometric bisection on
    :func:`riccati_gain` (the upper, achievable end of a bracket of relative width rtol).

    Raises
    ------
    SynthesisError
        ``"infeasible"`` if no level up to 1e6 is achievable.
    """
    hi = 1.0
    while riccati_gain(plant, hi) is None:
        hi *= 2.0
        if hi > 1e6:
            raise SynthesisError("hinf-delay: no level γ ≤ 1e6 is achievable", "infeasible")
    lo = hi
    while riccati_gain(plant, lo) is not None:
        lo *= 0.5
        if lo < 1e-9:
            return lo
    while hi / lo > 1.0 + rtol:
        mid = math.sqrt(hi * lo)
        if riccati_gain(plant, mid) is None:
            lo = mid
        else:
            hi = mid
    return hi


def _weights(design: DelayDesign) -> np.ndarray:
    """Row scaling from the loop certificate's z (the paper's (11)) to the design's."""
    w = np.array([design.disk_weight, design.angle_weight, design.rate_weight]) / 0.1
    return np.diag([*w, design.rho])


def synthesize_delay(design: DelayDesign = DEFAULT_DESIGN, *, dt: float = 0.01) -> DelayResult:
    """The ``hinf-delay`` controller, designed and certified (see the module notes).

    Raises
    ------
    SynthesisError
        ``"infeasible"`` when γ is below γ_min (no stabilizing Riccati solution),
        ``"not_stabilizing"`` / ``"gamma_exceeded"`` when the independent checks of the
        gain fail, ``"delay_range_infeasible"`` when the output-feedback loop is not stable
        at a delay of the range.
    """
    from furuta_gym.config import FurutaConfig

    start = time.perf_counter()
    plant = design_plant(dt, design)
    Phi, Gw, Gu, C1, D12 = plant
    g_min = optimal_level(plant)
    gv = (1.0 + design.backoff) * g_min if design.gamma is None else float(design.gamma)
    K = riccati_gain(plant, gv)
    if K is None:
        raise SynthesisError(
            f"hinf-delay: no H∞ state feedback at γ = {gv:.6g} (γ_min = {g_min:.6g})",
            "infeasible",
            gamma_estimate=gv,
        )
    Acl = Phi + Gu @ K
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if rho >= 1.0:
        raise SynthesisError(
            f"hinf-delay: the gain does not stabilize (ρ = {rho:.6f})",
            "not_stabilizing",
            gamma_estimate=gv,
        )
    norm = hinf_norm_discrete(Acl, Gw, C1 + D12 @ K, np.zeros((C1.shape[0], Gw.shape[1])))
    if not norm <= gv * (1.0 + NORM_RTOL):
        raise SynthesisError(
            f"hinf-delay: measured ‖T‖∞ = {norm:.6g} exceeds γ = {gv:.6g}",
            "gamma_exceeded",
            gamma_estimate=gv,
        )
    ctrl = lqg_design(
        dt,
        delay=design.nominal,
        angle_std=design.noise_std,
        gain=np.hstack([np.zeros((1, 1)), K]),
        name="hinf-delay",
    )
    lo, hi = design.delays
    config = FurutaConfig(control_hz=1.0 / dt)
    W = _weights(design)
    vertex: dict[int, float | None] = {}
    radius: dict[int, float] = {}
    for d in range(0, hi + 1):
        red = build_loop(config, ctrl, delay=d, model=published_model()).reduced()
        A_d, B_d, C_d = red.closed
        radius[d] = float(np.max(np.abs(np.linalg.eigvals(A_d))))
        norm_d = (
            hinf_norm_discrete(A_d, B_d, W @ C_d, np.zeros((C_d.shape[0], B_d.shape[1])))
            if radius[d] < 1.0
            else math.inf
        )
        vertex[d] = norm_d if math.isfinite(norm_d) else None
    feasible = [d for d, gd in vertex.items() if gd is not None]
    missing = [d for d in range(lo, hi + 1) if vertex[d] is None]
    if missing:
        raise SynthesisError(
            f"hinf-delay: designed for {design.nominal} steps, the loop is not stable at "
            f"delays {missing} of the range {design.delays} (stable at: {feasible})",
            "delay_range_infeasible",
            gamma_estimate=gv,
        )
    K = np.array(K, dtype=float)
    K.setflags(write=False)
    return DelayResult(
        controller=ctrl,
        gamma=gv,
        hinf_norm=norm,
        K=K,
        nominal=design.nominal,
        vertex_gamma=vertex,
        vertex_radius=radius,
        feasible_delays=feasible,
        gamma_min=g_min,
        status="riccati",
        solve_time=time.perf_counter() - start,
    )


@functools.lru_cache(maxsize=8)
def _cached(design: DelayDesign, dt: float) -> DelayResult:
    return synthesize_delay(design, dt=dt)


class HInfDelayController(StateSpaceController):
    """``hinf-delay``: the controller of :func:`synthesize_delay` (default design) as a policy."""

    name = "hinf-delay"

    def __init__(
        self, design: DelayDesign = DEFAULT_DESIGN, *, torque_limit: float = 0.2, dt: float = 0.01
    ) -> None:
        self.synthesis = _cached(design, float(dt))
        ctrl, rest = self.synthesis.controller, None
        if design == DEFAULT_DESIGN:  # the committed bits (baselines.designs), checked
            ctrl, rest, _ = frozen_realization("hinf-delay", ctrl)
        super().__init__(ctrl, rest=rest, torque_limit=torque_limit, dt=dt)


def describe(result: DelayResult) -> dict[str, Any]:
    """JSON-ready figures."""
    return {
        "gamma": result.gamma,
        "gamma_min": result.gamma_min,
        "hinf_norm": result.hinf_norm,
        "K": result.K.tolist(),
        "nominal_delay": result.nominal,
        "vertex_hinf_norm": {str(k): v for k, v in result.vertex_gamma.items()},
        "vertex_spectral_radius": {str(k): v for k, v in result.vertex_radius.items()},
        "feasible_delays": result.feasible_delays,
        "status": result.status,
        "solve_time": result.solve_time,
    }
