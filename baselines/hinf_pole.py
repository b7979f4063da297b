"""``hinf-pole``: the H∞ LMI of Theorem 1 with a Chilali-Gahinet D-stability region.

(The paper's section 7 names "regional pole constraints" as future work.)
The paper's (16) has lightly damped poles (about −2.5 ± 18.8j), which is why one step of
measurement delay destabilizes it. This design keeps the H∞ level of Theorem 1 and confines
the closed-loop poles of ``A + B2 K`` to an LMI region (Chilali & Gahinet, "H∞ design with
pole placement constraints: an LMI approach", IEEE TAC 41(3), 1996), the intersection of

* a minimum decay rate α (Re s < −α):           ``Z + Zᵀ + 2α Y < 0``;
* a disk of radius r centred at −q:             ``[[−r Y, q Y + Z], [q Y + Zᵀ, −r Y]] < 0``;
* a conic sector of half-angle θ = acos(ζ) (damping ratio ≥ ζ):
  ``[[sin θ (Z + Zᵀ), cos θ (Z − Zᵀ)], [cos θ (Zᵀ − Z), sin θ (Z + Zᵀ)]] < 0``;

with ``Z = A Y + B2 N`` and ``K = N Y⁻¹``. The region LMIs need the closed loop's own Lyapunov
matrix Y with ``N = K Y``, which (13) does not give: its slack V makes ``K = N V⁻¹``, and
``K Y`` is then not linear in the variables. (Setting V = Y makes it linear but is very
conservative: γ ≈ 543 with poles near −1.3.) So the H∞ condition is the one (13) reduces to
in its own proof, the bounded-real form (19) (:mod:`baselines.hinf`: a solution of (13)
gives one of (19) with the same Y and K), with the region LMIs on the same Y, as Chilali and
Gahinet do; γ is minimized under the region, or fixed (:data:`POLE_GAMMA`). The result is
certified like Theorem 1's: the H∞ LMI and each region LMI are rebuilt from the solution
with numpy and must be negative definite, the poles of A + B2 K must lie in the region, and
``‖T_zω‖∞ ≤ γ`` is measured independently (:func:`baselines.hinf.certify`).
The controller is the state feedback (15) on the env's velocity estimates
(:class:`baselines.controllers.HInfStateFeedback`), designed on the published matrices.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.controllers import HInfStateFeedback
from baselines.designs import frozen
from baselines.hinf import (
    SynthesisError,
    SynthesisResult,
    _brl_rows,
    _check_common,
    _check_lmi,
    _finish,
    _run,
)
from baselines.paper import PAPER_C1, PAPER_D12
from furuta_gym.linear import published_model

__all__ = [
    "DEFAULT_REGION",
    "POLE_BACKOFF",
    "POLE_GAMMA",
    "HInfPoleController",
    "PoleRegion",
    "design_gamma",
    "synthesize_pole",
]


@dataclass(frozen=True)
class PoleRegion:
    """An LMI region of the s-plane: decay rate, disk and damping (None: not imposed).

    Parameters
    ----------
    alpha : float, optional
        Minimum decay rate, 1/s: every pole has Re s ≤ −alpha.
    radius : float, optional
        Disk radius, rad/s, centred at ``-center``.
    center : float
        The disk's centre is at −center (1/s), default 0.
    zeta : float, optional
        Minimum damping ratio (0 < ζ < 1): the conic sector of half-angle acos ζ.
    """

    alpha: float | None = None
    radius: float | None = None
    center: float = 0.0
    zeta: float | None = None

    def __post_init__(self) -> None:
        for label in ("alpha", "radius"):
            v = getattr(self, label)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{label} must be a positive number, got {v!r}")
        if not (math.isfinite(self.center) and self.center >= 0):
            raise ValueError(f"center must be >= 0, got {self.center!r}")
        if self.zeta is not None and not (0 < self.zeta < 1):
            raise ValueError(f"zeta must be in (0, 1), got {self.zeta!r}")
        if self.alpha is not None and self.radius is not None:
            if self.alpha >= self.center + self.radius:
                raise ValueError("the decay rate lies outside the disk: the region is empty")

    def contains(self, poles: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether every pole (1/s) lies in the region."""
        s = np.asarray(poles, dtype=complex)
        ok = np.ones(s.shape, dtype=bool)
        if self.alpha is not None:
            ok &= s.real <= -self.alpha + tol
        if self.radius is not None:
            ok &= np.abs(s + self.center) <= self.radius * (1 + tol)
        if self.zeta is not None:
            theta = math.acos(self.zeta)
            ok &= np.abs(s.imag) * math.cos(theta) <= -s.real * math.sin(theta) + tol
        return bool(np.all(ok))

    def describe(self) -> str:
        """The region in words, e.g. ``Re s ≤ −1, |s + 0| ≤ 9.5, ζ ≥ 0.7``."""
        parts = []
        if self.alpha is not None:
            parts.append(f"Re s ≤ −{self.alpha:g}")
        if self.radius is not None:
            parts.append(f"|s + {self.center:g}| ≤ {self.radius:g}")
        if self.zeta is not None:
            parts.append(f"ζ ≥ {self.zeta:g}")
        return ", ".join(parts) or "the left half-plane"


#: The shipped region: decay ≥ 1/s, |s| ≤ 9.5 rad/s, ζ ≥ 0.7. A slow, damped loop is what
#: tolerates delay (``furuta certify``: stable up to 4 steps, 40 ms; delay margin 5 steps).
#: Smaller disks trade γ for delay margin (r = 3: γ = 19.9, margin 7 steps); some
#: neighbouring regions (r = 9 with ζ ≥ 0.7) end "optimal_inaccurate" in Clarabel.
DEFAULT_REGION = PoleRegion(alpha=1.0, radius=9.5, zeta=0.7)


def _region_rows(region: PoleRegion, Z: Any, Y: Any) -> list[Any]:
    """The region's LMI matrices (each must be < 0), for cvxpy or numpy operands."""
    import cvxpy as cp

    bmat = np.block if isinstance(Z, np.ndarray) else cp.bmat
    out = []
    if region.alpha is not None:
        out.append(Z + Z.T + 2 * region.alpha * Y)
    if region.radius is not None:
        r, q = region.radius, region.center
        out.append(bmat([[-r * Y, q * Y + Z], [q * Y + Z.T, -r * Y]]))
    if region.zeta is not None:
        th = math.acos(region.zeta)
        s, c = math.sin(th), math.cos(th)
        out.append(bmat([[s * (Z + Z.T), c * (Z - Z.T)], [c * (Z.T - Z), s * (Z + Z.T)]]))
    return out


#: the relative margin above the minimal γ at which a custom region is designed (see
#: synthesize_pole)
POLE_BACKOFF = 1e-3

#: The shipped design's fixed level (:data:`DEFAULT_REGION`), about 0.5 % above the
#: infimum: fixed-level solves end ``infeasible`` at 2.520 and ``optimal`` at 2.525 (on the
#: Haswell and Sandybridge kernels). Minimizing γ under this region ends
#: ``optimal_inaccurate`` on every kernel, stopping above the infimum at a γ that moves with
#: the kernel (2.5328 on Haswell and Zen, 2.5377 on Sandybridge); a level backed off from
#: it would carry that spread, so the shipped design solves once, at this fixed γ (the
#: previous design's level, 2.5353 on Haswell, to 4 decimals).
POLE_GAMMA = 2.5354


def synthesize_pole(
    region: PoleRegion = DEFAULT_REGION,
    *,
    model: tuple | None = None,
    gamma: float | None = None,
    margin: float = 1e-6,
    solver: str = "CLARABEL",
    backoff: float | None = POLE_BACKOFF,
) -> tuple[SynthesisResult, PoleRegion]:
    """H∞ state feedback (the bounded-real form (19) of (13)) with the poles in ``region``.

    With ``gamma``, one feasibility solve at that level (the shipped ``hinf-pole`` uses
    :data:`POLE_GAMMA`). Without it, two phases: minimize γ (an ``optimal_inaccurate``
    status is accepted as an estimate), then solve the LMIs again at
    γ = (1 + ``backoff``)·γ_min, where they are strictly feasible (the default
    :data:`POLE_BACKOFF`, 0.1 %). At the infimum itself Clarabel answers ``optimal`` on
    one CPU and ``optimal_inaccurate`` on another, so the design stops above it.
    ``backoff=None`` keeps the one-phase design and refuses anything but ``optimal``.
    Only the final solve must end ``optimal``, and its solution is accepted only after
    the independent checks of the module notes.

    Returns the certified :class:`baselines.hinf.SynthesisResult` (``lmi="brl+dstab"``)
    and the region. Raises :class:`baselines.hinf.SynthesisError` naming the status when the
    LMIs are infeasible or the certificate fails (``"region_violated"`` if a pole is outside).
    """
    import cvxpy as cp

    A, B1, B2 = published_model() if model is None else model
    (A, B1, B2, C1, D12), gamma, margin, backoff, solver = _check_common(
        A, B1, B2, PAPER_C1, PAPER_D12, gamma, margin, backoff if gamma is None else None, solver
    )
    n, m = A.shape[0], B2.shape[1]

    def build(g_fixed: float | None) -> tuple[Any, tuple[Any, Any], Any]:
        Y = cp.Variable((n, n), symmetric=True, name="Y")
        N = cp.Variable((m, n), name="N")
        g = cp.Variable(name="gamma") if g_fixed is None else cp.Constant(g_fixed)
        M = cp.bmat(_brl_rows(A, B1, B2, C1, D12, Y, N, g))
        cons = [0.5 * (M + M.T) << -margin * np.eye(M.shape[0]), Y >> margin * np.eye(n)]
        for R in _region_rows(region, A @ Y + B2 @ N, Y):
            cons.append(0.5 * (R + R.T) << -margin * np.eye(R.shape[0]))
        obj = cp.Minimize(g) if g_fixed is None else cp.Minimize(0)
        return cp.Problem(obj, cons), (Y, N), g

    (Y, N), g_val, status, elapsed, gamma_min, phase1 = _run(
        build, gamma, backoff, solver, None, "brl+dstab"
    )
    Yv = 0.5 * (Y.value + Y.value.T)
    Nv = np.array(N.value)
    K = np.linalg.solve(Yv, Nv.T).T  # K = N Y⁻¹ (Y symmetric)
    M = np.block(_brl_rows(A, B1, B2, C1, D12, Yv, Nv, g_val))
    for R in _region_rows(region, A @ Yv + B2 @ Nv, Yv):
        _check_lmi(R, margin, "D-region", g_val)
    result = _finish(
        (A, B1, B2, C1, D12),
        K,
        M,
        Yv,
        Nv,
        None,
        gamma=g_val,
        margin=margin,
        lmi="brl+dstab",
        variant="general",
        solver=solver,
        status=status,
        elapsed=elapsed,
        gamma_min=gamma_min,
        phase1=phase1,
    )
    if not region.contains(result.closed_loop_poles):
        raise SynthesisError(
            f"closed-loop poles {result.closed_loop_poles} outside {region.describe()}",
            "region_violated",
            gamma_estimate=g_val,
        )
    return result, region


def design_gamma(region: PoleRegion) -> float | None:
    """The fixed level a region is designed at: :data:`POLE_GAMMA` for the shipped
    :data:`DEFAULT_REGION`, None (minimize, then back off) for any other."""
    return POLE_GAMMA if region == DEFAULT_REGION else None


@functools.lru_cache(maxsize=8)
def _cached(region: PoleRegion) -> SynthesisResult:
    return synthesize_pole(region, gamma=design_gamma(region))[0]


class HInfPoleController(HInfStateFeedback):
    """``hinf-pole``: the gain of :func:`synthesize_pole` (default region, at
    :data:`POLE_GAMMA`) as state feedback."""

    name = "hinf-pole"

    def __init__(
        self,
        region: PoleRegion = DEFAULT_REGION,
        *,
        torque_limit: float = 0.2,
        dt: float = 0.01,
    ) -> None:
        result = _cached(region)
        K = result.K
        if region == DEFAULT_REGION:  # the committed bits (baselines.designs), checked against K
            K = frozen("hinf-pole", dt, {"K": K})["K"]
        super().__init__(K, torque_limit=torque_limit, dt=dt)
        self.synthesis = result  # its K: this run's solve (within designs.RTOL of self.K)
