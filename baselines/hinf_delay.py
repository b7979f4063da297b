"""``hinf-delay``: discrete-time H∞ dynamic output feedback for the plant the env runs, with
its measurement delay (the paper's section 7: "multiple time-varying delays").

Plant, at the control period Δt (exact zero-order hold of (10), published matrices)::

    x = [θ̇1, θ2, θ̇2, δ, y[k−1], …, y[k−D]],   δ_k = (θ1_k − θ1_{k−1})/Δt,   y = [δ, θ2]

The controller reads the measured angles only. θ1 enters as its increment δ over one
step, divided by Δt (a mean rate, rad/s, so that the states have like scales; the plant
does not depend on θ1, and a controller that saw θ1 itself would pull the
disk back home: the navigation needs it free, section 2), so every mode of the design plant
is stabilizable and detectable. ``D`` delay states hold the past readings and the
measurement of a plant with delay d reads ``y[k−d]``: the plants of a delay range differ
only in their output matrix C2.

Synthesis: the discrete bounded-real lemma with the Gahinet-Apkarian / Scherer change of
variables (Scherer, Gahinet & Chilali, "Multiobjective output-feedback control via LMI
optimization", IEEE TAC 42(7), 1997), full order, in cvxpy with Clarabel, for the nominal
delay. The performance output is the paper's z (11), the disturbance the magnets'
ω = [w, ẇ] of (10) plus reading noise of std ``noise_std`` (rad) on both readings.

The level γ: the shipped design (:data:`DEFAULT_DESIGN`) solves the LMI once, as a
feasibility problem at the fixed level :data:`DELAY_GAMMA` = 7.25. Minimizing γ here is a
marginal instance: its status and γ depend on the BLAS kernel (γ_min 5.577-5.581 on
OpenBLAS's Haswell, Sandybridge, Nehalem and Prescott kernels; for
``DelayDesign(nominal=1, delays=(1, 1))``, ``solver_error`` under its SkylakeX kernel, as
reported in issue 21 from an AVX-512 CPU), so a design that carried γ_min's last digits
would not be portable. Other designs (``gamma=None``) minimize γ (phase 1, an
``optimal_inaccurate`` status accepted as an estimate), then solve at
``(1 + backoff)·γ_min`` (phase 2). Either way only the solve at the final γ must end
``optimal``, and its solution is accepted only after independent checks: the LMI rebuilt
from the solution with numpy must be positive definite (margin/2), the recovered closed
loop Schur stable, and its ‖T_zω‖∞, measured by :func:`baselines.norms.hinf_norm_discrete`
(a Hamiltonian test, no solver), at most γ.

In the changed variables (X, Y, Â, B̂, Ĉ, D̂) the LMI is affine in C2 but the controller
recovered from them is not, so one set of variables cannot serve several delays.
Robustness over the range is therefore checked afterwards, for the one controller, without
an LMI: at each delay vertex d the closed loop must be Schur stable (spectral radius < 1)
with a finite ‖T_zω‖∞, measured independently. (The discrete bounded-real LMI of a vertex's
closed loop is not used: its eigenvector matrix has condition ~1e8-1e20, and Clarabel ends
it in ``solver_error`` at every vertex.) ``feasible_delays`` lists the vertices that pass;
the env's loop is then certified by :mod:`baselines.loop`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.controllers import StateSpaceController
from baselines.hinf import SynthesisError, _check_lmi, _solve
from baselines.loop import DiscreteController, zoh
from baselines.norms import hinf_norm_discrete
from baselines.paper import PAPER_C1, PAPER_D12
from furuta_gym.linear import published_model

__all__ = [
    "DEFAULT_DESIGN",
    "DELAY_GAMMA",
    "DelayDesign",
    "DelayResult",
    "HInfDelayController",
    "delay_plant",
    "synthesize_delay",
]


@dataclass(frozen=True)
class DelayDesign:
    """The options of :func:`synthesize_delay`.

    Parameters
    ----------
    nominal : int
        Delay the controller is synthesized for, steps.
    delays : (int, int)
        The range whose vertices are certified, steps (both ends included).
    noise_std : float
        Weight of the reading noise in the disturbance, rad.
    rho : float
        Weight of the torque in z (1 in the paper's (11)).
    backoff : float
        With ``gamma=None``: γ is minimized (phase 1), then the LMI is solved at
        ``(1 + backoff)·γ_min`` as a feasibility problem (phase 2), whose solution is the
        one certified.
    gamma : float, optional
        A fixed level: the LMI is solved once, at ``gamma``, without minimizing
        (see the module notes); None minimizes γ and backs off.
    """

    nominal: int = 2
    delays: tuple[int, int] = (0, 2)
    noise_std: float = 0.05
    rho: float = 10.0
    backoff: float = 0.3
    gamma: float | None = None

    def __post_init__(self) -> None:
        lo, hi = self.delays
        for v in (self.nominal, lo, hi):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"delays must be whole numbers of steps >= 0, got {v!r}")
        if not lo <= hi:
            raise ValueError(f"the delay range must have low <= high, got {self.delays}")
        for label in ("noise_std", "rho", "backoff"):
            v = getattr(self, label)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{label} must be positive, got {v!r}")
        g = self.gamma
        if g is not None and (isinstance(g, bool) or not (math.isfinite(g) and g > 0)):
            raise ValueError(f"gamma must be positive, got {g!r}")


#: The shipped design's fixed level: 1.3 × the γ_min ≈ 5.58 of the nominal delay of 2 steps,
#: rounded to 7.25 (the previous design's backed-off level, 7.2508 on Haswell).
DELAY_GAMMA = 7.25

DEFAULT_DESIGN = DelayDesign(gamma=DELAY_GAMMA)

#: Bound on X and Y while γ is minimized (phase 1).
BOUND = 1e4


@dataclass(frozen=True)
class DelayResult:
    """A certified ``hinf-delay`` controller.

    Attributes
    ----------
    controller : DiscreteController
        The controller on the env's observation.
    gamma : float
        The level certified by the LMI at the nominal delay.
    hinf_norm : float
        ‖T_zω‖∞ of the nominal closed loop, measured independently (≤ gamma).
    nominal : int
        The synthesis delay, steps.
    vertex_gamma : dict of int to float or None
        Per delay of the design plant (0 to its chain length), the measured ‖T_zω‖∞ of the
        closed loop; None when it is not Schur stable.
    vertex_radius : dict of int to float
        Per delay, the closed loop's spectral radius (< 1: stable).
    feasible_delays : list of int
        The delays whose closed loop is stable with a finite ‖T_zω‖∞.
    lmi_max_eig : float
        Smallest eigenvalue of the nominal LMI rebuilt from the solution (> 0).
    status : str
        Solver status of the final solve (always ``"optimal"``).
    solve_time : float
        Wall time of the solves, s.
    gamma_min : float or None
        The minimized γ of phase 1 (None at a fixed ``gamma``).
    phase1_status : str or None
        Its solver status (None at a fixed ``gamma``).
    """

    controller: DiscreteController
    gamma: float
    hinf_norm: float
    nominal: int
    vertex_gamma: dict[int, float | None]
    vertex_radius: dict[int, float]
    feasible_delays: list[int]
    lmi_max_eig: float
    status: str
    solve_time: float
    gamma_min: float | None = None
    phase1_status: str | None = None


def delay_plant(dt: float, delay: int, chain: int, design: DelayDesign = DEFAULT_DESIGN):
    """(A, B1, B2, C1, D11, D12, C2, D21) of the design plant with ``chain`` delay pairs,
    read at ``delay`` (see the module notes)."""
    if not 0 <= delay <= chain:
        raise ValueError(f"delay {delay} outside the chain of {chain} steps")
    A3, B13, B23 = published_model()
    Phi, G = zoh(A3, np.hstack([B23, B13]), dt)
    # θ1's increment over a step: the integral of θ̇1, from the 4-state ZOH.
    from baselines.loop import plant_model
    from furuta_gym.config import FurutaConfig

    A4, Bu4, Bw4 = plant_model(FurutaConfig(), (A3, B13, B23))
    Phi4, G4 = zoh(A4, np.hstack([Bu4, Bw4]), dt)
    n = 4 + 2 * chain
    nw = 2 + 2  # ω = [w, ẇ] and the two reading noises
    A = np.zeros((n, n))
    A[:3, :3] = Phi
    A[3, :3] = Phi4[0, 1:] / dt
    B2 = np.zeros((n, 1))
    B2[:3] = G[:, :1]
    B2[3] = G4[0, 0] / dt
    B1 = np.zeros((n, nw))
    B1[:3, :2] = G[:, 1:]
    B1[3, :2] = G4[0, 1:] / dt
    now = np.zeros((2, n))
    now[0, 3] = 1.0  # δ
    now[1, 1] = 1.0  # θ2
    if chain:
        A[4:6] = now
        for j in range(1, chain):
            A[4 + 2 * j : 6 + 2 * j, 2 + 2 * j : 4 + 2 * j] = np.eye(2)
    C2 = now if delay == 0 else np.eye(n)[4 + 2 * (delay - 1) : 4 + 2 * delay]
    D21 = np.zeros((2, nw))
    D21[:, 2:] = design.noise_std * np.diag([math.sqrt(2.0) / dt, 1.0])  # δ: two readings
    C1 = np.zeros((4, n))
    C1[:, :3] = PAPER_C1
    D12 = design.rho * PAPER_D12
    D11 = np.zeros((4, nw))
    return A, B1, B2, C1, D11, D12, C2, D21


def _of_rows(A, B1, B2, C1, D11, D12, C2, D21, X, Y, Ah, Bh, Ch, Dh, g):
    """Scherer's discrete bounded-real LMI in the changed variables (must be > 0)."""
    import cvxpy as cp

    num = isinstance(X, np.ndarray)
    bmat = np.block if num else cp.bmat
    n, q, p = A.shape[0], B1.shape[1], C1.shape[0]
    eye = np.eye(n)
    AA = bmat([[A @ X + B2 @ Ch, A + B2 @ Dh @ C2], [Ah, Y @ A + Bh @ C2]])
    BB = bmat([[B1 + B2 @ Dh @ D21], [Y @ B1 + Bh @ D21]])
    CC = bmat([[C1 @ X + D12 @ Ch, C1 + D12 @ Dh @ C2]])
    DD = D11 + D12 @ Dh @ D21
    P = bmat([[X, eye], [eye, Y]])
    Z = np.zeros
    return bmat(
        [
            [P, Z((2 * n, q)), AA.T, CC.T],
            [Z((q, 2 * n)), g * np.eye(q), BB.T, DD.T],
            [AA, BB, P, Z((2 * n, p))],
            [CC, DD, Z((p, 2 * n)), g * np.eye(p)],
        ]
    )


def _closed(A, B1, B2, C1, D11, D12, C2, D21, Ak, Bk, Ck, Dk):
    Acl = np.block([[A + B2 @ Dk @ C2, B2 @ Ck], [Bk @ C2, Ak]])
    Bcl = np.vstack([B1 + B2 @ Dk @ D21, Bk @ D21])
    Ccl = np.hstack([C1 + D12 @ Dk @ C2, D12 @ Ck])
    Dcl = D11 + D12 @ Dk @ D21
    return Acl, Bcl, Ccl, Dcl


def synthesize_delay(
    design: DelayDesign = DEFAULT_DESIGN, *, dt: float = 0.01, margin: float = 1e-7
) -> DelayResult:
    """The ``hinf-delay`` controller, synthesized and certified (see the module notes).

    Raises
    ------
    SynthesisError
        Naming the solver status when the nominal LMI is infeasible or inaccurate, or the
        certificate fails (``"lmi_not_negative"``, ``"not_stabilizing"``,
        ``"gamma_exceeded"``, ``"delay_range_infeasible"`` when a vertex of the requested
        range is not certified).
    """
    import cvxpy as cp

    lo, hi = design.delays
    chain = max(hi, design.nominal)
    plant = delay_plant(dt, design.nominal, chain, design)
    A, _, B2, _, _, _, C2, _ = plant
    n, m, py = A.shape[0], B2.shape[1], C2.shape[0]

    def build(g_fixed: float | None):
        X = cp.Variable((n, n), symmetric=True)
        Y = cp.Variable((n, n), symmetric=True)
        Ah = cp.Variable((n, n))
        Bh = cp.Variable((n, py))
        Ch = cp.Variable((m, n))
        Dh = cp.Variable((m, py))
        g = cp.Variable() if g_fixed is None else cp.Constant(g_fixed)
        M = _of_rows(*plant, X, Y, Ah, Bh, Ch, Dh, g)
        cons = [0.5 * (M + M.T) >> margin * np.eye(M.shape[0])]
        if g_fixed is None:  # the infimum may need unbounded X, Y: bound them
            cons += [X << BOUND * np.eye(n), Y << BOUND * np.eye(n)]
        # Phase 2 is a pure feasibility problem (a bounded objective such as trace(X + Y)
        # makes Clarabel fail on this plant).
        obj = cp.Minimize(g) if g_fixed is None else cp.Minimize(0)
        return cp.Problem(obj, cons), (X, Y, Ah, Bh, Ch, Dh), g

    g1 = status1 = None
    t1 = 0.0
    if design.gamma is None:
        prob, _, g = build(None)
        status1, t1 = _solve(prob, "CLARABEL", None)
        g1 = None if g.value is None else float(g.value)
        if status1 not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or g1 is None or not g1 > 0:
            raise SynthesisError(
                f"hinf-delay: minimizing γ at delay {design.nominal} ended with status {status1!r}",
                status1,
                gamma_estimate=g1,
            )
        gv = (1.0 + design.backoff) * g1
    else:
        gv = design.gamma
    prob, (X, Y, Ah, Bh, Ch, Dh), _ = build(gv)
    status, t2 = _solve(prob, "CLARABEL", None)
    elapsed = t1 + t2
    if status != cp.OPTIMAL or X.value is None:
        raise SynthesisError(
            f"hinf-delay: the output-feedback LMI at delay {design.nominal}, γ = {gv:.6g}, "
            f"ended with status {status!r}",
            status,
            gamma_estimate=gv,
        )
    Xv, Yv = 0.5 * (X.value + X.value.T), 0.5 * (Y.value + Y.value.T)
    Av, Bv, Cv, Dv = Ah.value, Bh.value, Ch.value, Dh.value
    Mv = _of_rows(*plant, Xv, Yv, Av, Bv, Cv, Dv, gv)
    lam = -_check_lmi(-Mv, margin, "hinf-delay", gv)
    # Controller recovery: M Nᵀ = I − X Y with M = I.
    Nm = np.eye(n) - Yv @ Xv
    Dk = Dv
    Ck = Cv - Dk @ C2 @ Xv
    Bk = np.linalg.solve(Nm, Bv - Yv @ B2 @ Dk)
    Ak = np.linalg.solve(Nm, Av - Nm @ Bk @ C2 @ Xv - Yv @ B2 @ Ck - Yv @ (A + B2 @ Dk @ C2) @ Xv)
    ctrl = (Ak, Bk, Ck, Dk)
    Acl, Bcl, Ccl, Dcl = _closed(*plant, *ctrl)
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if rho >= 1.0:
        raise SynthesisError(
            f"hinf-delay: the recovered controller does not stabilize (ρ = {rho:.6f})",
            "not_stabilizing",
            gamma_estimate=gv,
        )
    norm = hinf_norm_discrete(Acl, Bcl, Ccl, Dcl)
    if not norm <= gv * (1 + 1e-5):
        raise SynthesisError(
            f"hinf-delay: measured ‖T‖∞ = {norm:.6g} exceeds γ = {gv:.6g}",
            "gamma_exceeded",
            gamma_estimate=gv,
        )
    vertex: dict[int, float | None] = {}
    radius: dict[int, float] = {}
    for d in range(0, chain + 1):
        Acl_d, Bcl_d, Ccl_d, Dcl_d = _closed(*delay_plant(dt, d, chain, design), *ctrl)
        radius[d] = float(np.max(np.abs(np.linalg.eigvals(Acl_d))))
        norm_d = hinf_norm_discrete(Acl_d, Bcl_d, Ccl_d, Dcl_d)  # inf when unstable
        vertex[d] = norm_d if radius[d] < 1.0 and math.isfinite(norm_d) else None
    feasible = [d for d, gd in vertex.items() if gd is not None]
    missing = [d for d in range(lo, hi + 1) if vertex.get(d) is None]
    if missing:
        raise SynthesisError(
            f"hinf-delay: designed for {design.nominal} steps, the closed loop is not stable "
            f"at delays {missing} of the range {design.delays} (stable at: {feasible})",
            "delay_range_infeasible",
            gamma_estimate=gv,
        )
    return DelayResult(
        controller=_as_env_controller(ctrl, dt),
        gamma=gv,
        hinf_norm=norm,
        nominal=design.nominal,
        vertex_gamma=vertex,
        vertex_radius=radius,
        feasible_delays=feasible,
        lmi_max_eig=lam,
        status=status,
        solve_time=elapsed,
        gamma_min=g1,
        phase1_status=status1,
    )


def _as_env_controller(ctrl, dt: float) -> DiscreteController:
    """The controller on the env's observation: δ = θ1 − (previous θ1) by one more state."""
    Ak, Bk, Ck, Dk = ctrl
    nk = Ak.shape[0]
    # ξ = [s = previous θ1 reading, x_k];  input o = [θ1, θ2, θ̇1, θ̇2].
    Ac = np.zeros((nk + 1, nk + 1))
    Bc = np.zeros((nk + 1, 4))
    Ac[0, 0] = 0.0
    Bc[0, 0] = 1.0  # s⁺ = θ1
    Ac[1:, 1:] = Ak
    Ac[1:, 0] = -Bk[:, 0] / dt  # δ = (θ1 − s)/Δt
    Bc[1:, 0] = Bk[:, 0] / dt
    Bc[1:, 1] = Bk[:, 1]
    Cc = np.zeros((1, nk + 1))
    Cc[0, 1:] = Ck[0]
    Cc[0, 0] = -Dk[0, 0] / dt
    Dc = np.zeros((1, 4))
    Dc[0, 0], Dc[0, 1] = Dk[0, 0] / dt, Dk[0, 1]
    return DiscreteController(Ac, Bc, Cc, Dc, dt, "hinf-delay")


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
        super().__init__(self.synthesis.controller, torque_limit=torque_limit, dt=dt)


def describe(result: DelayResult) -> dict[str, Any]:
    """JSON-ready figures."""
    return {
        "gamma": result.gamma,
        "hinf_norm": result.hinf_norm,
        "nominal_delay": result.nominal,
        "vertex_hinf_norm": {str(k): v for k, v in result.vertex_gamma.items()},
        "vertex_spectral_radius": {str(k): v for k, v in result.vertex_radius.items()},
        "feasible_delays": result.feasible_delays,
        "lmi_max_eig": result.lmi_max_eig,
        "status": result.status,
        "gamma_min": result.gamma_min,
        "phase1_status": result.phase1_status,
        "solve_time": result.solve_time,
    }
