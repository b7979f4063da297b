"""H∞ state-feedback synthesis by LMIs: Theorem 1 of the paper (LMI (13)) and the standard
bounded-real lemma, each with an independent numerical certificate.

The plant is (10)-(11)::

    ẋ = A x + B1 ω + B2 u,     z = C1 x + D12 u,      u = K x

with x ∈ Rⁿ, ω ∈ R^q, u ∈ R^m and z ∈ R^p. A gain is an "H∞ controller of level γ" when
A + B2 K is Hurwitz and the closed loop ω → z has ``‖T_zω‖∞ < γ`` (Definition 1 with (12):
``V̇ + γ⁻¹ zᵀz − γ ωᵀω < 0`` integrates to ``‖z‖₂ ≤ γ ‖ω‖₂``; the text's "γ²" is a slip).

LMI (13) and its proof (appendix 9.2), as checked here
-----------------------------------------------------
Printed (13), with * the symmetric entries (6×6 blocks)::

    [ −(Vᵀ + V)        *     *     *     *     *  ]
    [ A V + Y + B2 N   −Y    *     *     *     *  ]
    [ 0                B1ᵀ   −γI   *     *     *  ]   < 0,     K = N V⁻¹      (13), (14)
    [ C1 V             0     0     −γI   *     *  ]
    [ N                0     0     0     −γI   *  ]
    [ V                0     0     0     0     −Y ]

The printed LMI is correct (a sufficient condition); the proof has only typographical slips.
Written as ``Ψ + Pᵀ Vᵀ S + Sᵀ V P`` with ``P = [I 0 0 0 0 0]`` and
``S = [−I, (A + B2K)ᵀ, 0, C1ᵀ, Kᵀ, I]`` (N = K V), the projection lemma's null-space condition
on S gives, after a Schur complement on the last block (the proof's (20); its (3,1) block
should read ``C1 Y``, and the last row of 𝒩_S is ``[0 0 0 0 I]``)::

    [ (A+B2K) Y + Y (A+B2K)ᵀ   B1    Y C1ᵀ   Y Kᵀ ]
    [ B1ᵀ                      −γI   0       0    ]  < 0,
    [ C1 Y                     0     −γI     0    ]
    [ K Y                      0     0       −γI  ]

which with ``X = Y⁻¹`` is (19), the bounded-real lemma for ``‖T_zω‖∞ < γ`` with
``Cclᵀ Ccl = C1ᵀC1 + KᵀK``. That is ``(C1 + D12 K)ᵀ(C1 + D12 K)`` exactly when
``D12ᵀ[C1 D12] = [0 I]`` (the paper's H∞ assumption, true for its C1, D12). The block
``−(Vᵀ + V) < 0`` makes V invertible, and ``−Y < 0`` makes Y > 0.

The other null-space condition (on P) additionally requires ``Y > B1 B1ᵀ / γ``; that is why
(13) is only sufficient and is more conservative than the bounded-real lemma
(:func:`synthesize_brl`): a solution (Y, V, N, γ) of (13) gives a solution (Y, K Y, γ) of
the BRL with the same Y and K (checked in the tests), not conversely in general. On the
published model the extra condition is active at the optimum of (13) and the gap is large:
minimized γ ≈ 4.16 for (13) against an infimum ≈ 1.14 for the BRL (see
:func:`optimal_state_feedback_gamma`), while the true closed-loop norm of the (13)-optimal
gain is ≈ 2.14.

The paper's numbers
-------------------
On the published matrices, with the paper's C1 and D12 (``furuta design``):

* LMI (13) is feasible at the published γ = 4.9139 (K = [0.0838, 1.7979, 0.3177]).
* The minimized γ is 4.1608, with K = [0.1202, 2.4531, 0.4280] (closed-loop
  ‖T_zω‖∞ = 2.139, poles -38.6, -5.37 ± 1.38j).
* The paper's K = [0.1627, 4.5475, 0.7761] is stabilizing (poles -97.5, -5.95,
  -2.79) with an independently measured ‖T_zω‖∞ = 2.9025 ≤ 4.9139; the
  smallest γ that (13) proves for it is 4.448.

The solution of an LMI is not unique: the solver returns one point of a
convex set, and any feasible (Y, V, N) gives a valid gain. The paper's K came
from Matlab's LMI toolbox with unstated settings, so it is not expected digit
for digit; what is reproduced is the claim (a certified gain at γ ≤ 4.9139).

General D12
-----------
Rows 4-5 of (13) stand for the performance output through its Gram matrix only. For a general
D12 this module (``variant="general"``, the default) uses one block row
``C1 V + D12 N = (C1 + D12 K) V`` against ``−γ I_p``, for which the argument above goes
through unchanged with ``Ccl = C1 + D12 K``. For the paper's data the two forms are equivalent
(identical Schur complements); ``variant="printed"`` builds (13) literally, and is accepted
only when ``D12ᵀ[C1 D12] = [0 I]``.

Strictness and certificate
--------------------------
Strict inequalities are imposed with an explicit margin: ``LMI ⪯ −margin·I`` and
``Y ⪰ margin·I``. After each solve, nothing is trusted from the solver except its variable
values: the LMI matrix is re-assembled with numpy, its largest eigenvalue must be
``≤ −margin/2`` (the solver may eat half of the margin; Clarabel is accurate to ~1e-8
relative, and any value < 0 already proves the strict LMI), ``A + B2 K`` must be Hurwitz, and
the closed-loop H∞ norm measured by :func:`baselines.norms.hinf_norm` must be
``≤ γ·(1 + 1e-6)`` (the LMI proves ``< γ``; the allowance covers the rounding of
``K = N V⁻¹`` and the norm's own accuracy). Any failure raises :class:`SynthesisError`.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines._checks import as_matrix, check_positive, check_synthesis_data
from baselines.norms import closed_loop, hinf_norm

__all__ = [
    "Certificate",
    "CertificateError",
    "SynthesisError",
    "SynthesisResult",
    "certify",
    "gain_level",
    "optimal_state_feedback_gamma",
    "riccati_state_feedback",
    "synthesize",
    "synthesize_brl",
]

#: SDP-capable solvers that cvxpy can call (the name must also be installed).
SDP_SOLVERS = frozenset({"CLARABEL", "SCS", "MOSEK", "CVXOPT", "SDPA", "COPT"})

#: Relative allowance on ``‖T_zω‖∞ ≤ γ`` in the certificate.
NORM_RTOL = 1e-6

#: ``cond(V)`` (or ``cond(Y)``) above which V is treated as singular.
MAX_COND = 1e12


class SynthesisError(RuntimeError):
    """A synthesis or certificate failure.

    Attributes
    ----------
    status : str
        The cvxpy status (``"infeasible"``, ``"optimal_inaccurate"``, …) or the failed check
        (``"solver_error"``, ``"singular_V"``, ``"singular_Y"``, ``"lmi_not_negative"``,
        ``"not_stabilizing"``, ``"gamma_exceeded"``).
    gamma_estimate : float or None
        The solver's γ when it returned one (for example with an inaccurate status).
    """

    def __init__(self, message: str, status: str, *, gamma_estimate: float | None = None):
        super().__init__(f"[{status}] {message}")
        self.status = status
        self.gamma_estimate = gamma_estimate


class CertificateError(SynthesisError):
    """:func:`certify` failed: the gain is not stabilizing or exceeds the H∞ level γ."""


@dataclass(frozen=True)
class Certificate:
    """Independent check of a state-feedback gain on the plant (10)-(11).

    Attributes
    ----------
    closed_loop_poles : ndarray, shape (n,)
        Eigenvalues of ``A + B2 K`` (1/s), sorted by real part.
    spectral_abscissa : float
        Their largest real part (1/s); negative.
    hinf_norm : float
        ``‖T_zω‖∞`` of the closed loop (:func:`baselines.norms.hinf_norm`, rtol 1e-9).
    gamma : float or None
        The level checked against, if any.
    """

    closed_loop_poles: np.ndarray
    spectral_abscissa: float
    hinf_norm: float
    gamma: float | None


@dataclass(frozen=True)
class SynthesisResult:
    """A certified H∞ state-feedback gain (``u = +K x``) and how it was obtained.

    Attributes
    ----------
    K : ndarray, shape (m, n)
        The gain, N·m per unit of state for the Furuta model.
    gamma : float
        The certified level: ``‖T_zω‖∞ < gamma`` (minimized, given, or backed off).
    status : str
        The solver status of the final solve (always ``"optimal"``), or
        :data:`RICCATI_GAIN_STATUS` for a BRL gain from the Riccati equation.
    solve_time : float
        Wall-clock time of the cvxpy solve calls (s), compilation included.
    lmi : str
        ``"theorem1"`` (LMI (13)) or ``"brl"`` (bounded-real lemma).
    solver : str
        The cvxpy solver name.
    variant : str
        ``"general"`` or ``"printed"`` for Theorem 1 (see the module notes); ``"brl"``.
    margin : float
        The strictness margin used.
    lmi_max_eig : float
        Largest eigenvalue of the LMI matrix re-assembled from the solution (≤ −margin/2;
        ≈ 0, not a certificate, for a Riccati gain).
    closed_loop_poles : ndarray, shape (n,)
        Eigenvalues of ``A + B2 K`` (1/s).
    hinf_norm : float
        Independently measured ``‖T_zω‖∞`` (≤ gamma).
    cond_V : float or None
        Condition number of V (Theorem 1); None for the BRL.
    cond_Y : float
        Condition number of Y.
    Y, N : ndarray
        The solution (n×n symmetric, m×n).
    V : ndarray or None
        The slack variable of (13); None for the BRL.
    gamma_min : float or None
        With ``backoff``: the minimized γ of phase 1 (for Theorem 1, the LMI's; for the BRL,
        the exact infimum by Riccati bisection). Only the final ``gamma`` is certified.
    phase1_status : str or None
        With ``backoff``: the solver status of phase 1 (:data:`RICCATI_STATUS` for the BRL).
    """

    K: np.ndarray
    gamma: float
    status: str
    solve_time: float
    lmi: str
    solver: str
    variant: str
    margin: float
    lmi_max_eig: float
    closed_loop_poles: np.ndarray
    hinf_norm: float
    cond_V: float | None
    cond_Y: float
    Y: np.ndarray
    N: np.ndarray
    V: np.ndarray | None = None
    gamma_min: float | None = None
    phase1_status: str | None = None


# --------------------------------------------------------------------------- validation
def _check_solver(solver: Any) -> str:
    if not isinstance(solver, str):
        raise ValueError(f"solver must be a string, got {solver!r}")
    import cvxpy as cp

    name = solver.upper()
    installed = set(cp.installed_solvers())
    if name not in SDP_SOLVERS:
        raise ValueError(
            f"unknown or non-SDP solver {solver!r}; SDP solvers installed: "
            f"{sorted(SDP_SOLVERS & installed)}"
        )
    if name not in installed:
        raise ValueError(
            f"solver {solver!r} is not installed; SDP solvers installed: "
            f"{sorted(SDP_SOLVERS & installed)}"
        )
    return name


def _check_common(
    A: Any, B1: Any, B2: Any, C1: Any, D12: Any, gamma: Any, margin: Any, backoff: Any, solver: Any
) -> tuple[tuple[np.ndarray, ...], float | None, float, float | None, str]:
    data = check_synthesis_data(A, B1, B2, C1, D12)
    g = None if gamma is None else check_positive(gamma, "gamma")
    margin = check_positive(margin, "margin")
    if backoff is not None:
        backoff = check_positive(backoff, "backoff")
        if g is not None:
            raise ValueError("backoff applies only when gamma is minimized (gamma=None)")
    return data, g, margin, backoff, _check_solver(solver)


def _is_normalized(C1: np.ndarray, D12: np.ndarray, atol: float = 1e-12) -> bool:
    """The H∞ assumption ``D12ᵀ[C1 D12] = [0 I]``."""
    m = D12.shape[1]
    return bool(
        np.allclose(D12.T @ C1, 0.0, atol=atol) and np.allclose(D12.T @ D12, np.eye(m), atol=atol)
    )


# ------------------------------------------------------------------------------ LMIs
def _theorem1_rows(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    Y: Any,
    V: Any,
    N: Any,
    gamma: Any,
    variant: str,
) -> list[list[Any]]:
    """Both triangles of LMI (13) (works for cvxpy expressions and numpy arrays alike)."""
    n, q = B1.shape
    m = B2.shape[1]
    p = C1.shape[0]

    def Z(r: int, c: int) -> np.ndarray:
        return np.zeros((r, c))

    R2 = A @ V + Y + B2 @ N
    if variant == "printed":
        C1V = C1 @ V
        return [
            [-(V + V.T), R2.T, Z(n, q), C1V.T, N.T, V.T],
            [R2, -Y, B1, Z(n, p), Z(n, m), Z(n, n)],
            [Z(q, n), B1.T, -gamma * np.eye(q), Z(q, p), Z(q, m), Z(q, n)],
            [C1V, Z(p, n), Z(p, q), -gamma * np.eye(p), Z(p, m), Z(p, n)],
            [N, Z(m, n), Z(m, q), Z(m, p), -gamma * np.eye(m), Z(m, n)],
            [V, Z(n, n), Z(n, q), Z(n, p), Z(n, m), -Y],
        ]
    CV = C1 @ V + D12 @ N
    return [
        [-(V + V.T), R2.T, Z(n, q), CV.T, V.T],
        [R2, -Y, B1, Z(n, p), Z(n, n)],
        [Z(q, n), B1.T, -gamma * np.eye(q), Z(q, p), Z(q, n)],
        [CV, Z(p, n), Z(p, q), -gamma * np.eye(p), Z(p, n)],
        [V, Z(n, n), Z(n, q), Z(n, p), -Y],
    ]


def _brl_rows(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    Y: Any,
    N: Any,
    gamma: Any,
) -> list[list[Any]]:
    """Both triangles of the bounded-real-lemma LMI in ``Y = X⁻¹``, ``N = K Y``::

    [ A Y + Y Aᵀ + B2 N + Nᵀ B2ᵀ   B1     (C1 Y + D12 N)ᵀ ]
    [ B1ᵀ                          −γI    0               ]  < 0
    [ C1 Y + D12 N                 0      −γI             ]
    """
    q = B1.shape[1]
    p = C1.shape[0]
    T = A @ Y + B2 @ N
    CY = C1 @ Y + D12 @ N
    return [
        [T + T.T, B1, CY.T],
        [B1.T, -gamma * np.eye(q), np.zeros((q, p))],
        [CY, np.zeros((p, q)), -gamma * np.eye(p)],
    ]


def _solve(prob: Any, solver: str, solver_options: dict[str, Any] | None) -> tuple[str, float]:
    import cvxpy as cp

    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate solutions; the status is handled by the caller.
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            prob.solve(solver=solver, **(solver_options or {}))
    except cp.error.SolverError as exc:
        raise SynthesisError(f"{solver} failed: {exc}", "solver_error") from exc
    return str(prob.status), time.perf_counter() - start


def _run(
    build: Any,
    gamma: float | None,
    backoff: float | None,
    solver: str,
    solver_options: dict[str, Any] | None,
    what: str,
) -> tuple[Any, float, str, float, float | None, str | None]:
    """Solve (one or two phases). ``build(gamma)`` returns (problem, variables, gamma_expr)."""
    import cvxpy as cp

    gamma_min = phase1_status = None
    elapsed = 0.0
    if gamma is None:
        prob, var, g = build(None)
        status, t = _solve(prob, solver, solver_options)
        elapsed += t
        g_val = None if g.value is None else float(g.value)
        if backoff is None:
            if status != cp.OPTIMAL:
                hint = (
                    "; the infimum may be reached only with an unbounded gain: pass "
                    "backoff=… or a fixed gamma"
                    if status == cp.OPTIMAL_INACCURATE
                    else ""
                )
                raise SynthesisError(
                    f"{what}: minimizing γ ended with status {status!r} (γ ≈ {g_val}){hint}",
                    status,
                    gamma_estimate=g_val,
                )
            assert g_val is not None  # cvxpy sets every value of an OPTIMAL problem
            return var, g_val, status, elapsed, None, None
        if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or g_val is None or g_val <= 0:
            raise SynthesisError(
                f"{what}: phase 1 (minimize γ) ended with status {status!r}",
                status,
                gamma_estimate=g_val,
            )
        gamma_min, phase1_status = g_val, status
        gamma = (1.0 + backoff) * g_val
    prob, var, _ = build(gamma)
    status, t = _solve(prob, solver, solver_options)
    elapsed += t
    if status != cp.OPTIMAL:
        raise SynthesisError(
            f"{what}: the LMI at γ = {gamma:.6g} ended with status {status!r}",
            status,
            gamma_estimate=gamma,
        )
    return var, gamma, status, elapsed, gamma_min, phase1_status


def _check_lmi(M: np.ndarray, margin: float, what: str, gamma: float) -> float:
    M = 0.5 * (M + M.T)
    lam = float(np.max(np.linalg.eigvalsh(M)))
    if not lam <= -0.5 * margin:
        raise SynthesisError(
            f"{what}: the re-assembled LMI has max eigenvalue {lam:.3e} > −margin/2 = "
            f"{-0.5 * margin:.3e}",
            "lmi_not_negative",
            gamma_estimate=gamma,
        )
    return lam


# ------------------------------------------------------------------------ public API
def certify(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    K: np.ndarray,
    gamma: float | None = None,
    *,
    rtol: float = NORM_RTOL,
) -> Certificate:
    """Check a gain independently of how it was found: stability and ``‖T_zω‖∞ ≤ γ``.

    Parameters
    ----------
    A, B1, B2, C1, D12 : ndarray
        The plant (10)-(11), shapes (n, n), (n, q), (n, m), (p, n), (p, m).
    K : ndarray, shape (m, n)
        State-feedback gain, ``u = +K x``.
    gamma : float, optional
        H∞ level to check; when omitted, only stability is checked (and the norm reported).
    rtol : float, optional
        Relative allowance: the check is ``‖T_zω‖∞ ≤ γ·(1 + rtol)``.

    Returns
    -------
    Certificate
        Closed-loop poles, spectral abscissa, H∞ norm and the γ checked.

    Raises
    ------
    CertificateError
        ``status="not_stabilizing"`` if ``A + B2 K`` has an eigenvalue with real part ≥ 0;
        ``status="gamma_exceeded"`` if the norm exceeds the allowance.
    ValueError
        On wrong shapes, non-finite entries, or a γ or rtol that is not positive.
    """
    Acl, Bcl, Ccl, Dcl = closed_loop(A, B1, B2, C1, D12, K)
    g = None if gamma is None else check_positive(gamma, "gamma")
    rtol = check_positive(rtol, "rtol")
    poles = np.linalg.eigvals(Acl)
    poles = poles[np.argsort(poles.real)]
    abscissa = float(np.max(poles.real))
    if abscissa >= 0.0:
        raise CertificateError(
            f"A + B2 K is not Hurwitz (spectral abscissa {abscissa:.4g} 1/s)",
            "not_stabilizing",
            gamma_estimate=g,
        )
    norm = hinf_norm(Acl, Bcl, Ccl, Dcl, rtol=1e-9)
    if g is not None and not norm <= g * (1.0 + rtol):
        raise CertificateError(
            f"closed-loop ‖T_zω‖∞ = {norm:.6g} exceeds γ = {g:.6g}",
            "gamma_exceeded",
            gamma_estimate=g,
        )
    poles.setflags(write=False)
    return Certificate(poles, abscissa, norm, g)


def synthesize(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    *,
    gamma: float | None = None,
    solver: str = "CLARABEL",
    margin: float = 1e-6,
    variant: str = "general",
    backoff: float | None = None,
    solver_options: dict[str, Any] | None = None,
) -> SynthesisResult:
    """H∞ state feedback from Theorem 1: LMI (13), ``u = N V⁻¹ x`` (14).

    Variables: Y (n×n symmetric), V (n×n, not symmetric), N (m×n) and, when ``gamma`` is
    None, the scalar γ, which is minimized. With a given ``gamma`` the LMI is a feasibility
    problem at that level.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix of (10) (1/s).
    B1 : ndarray, shape (n, q)
        Perturbation input of (10).
    B2 : ndarray, shape (n, m)
        Control input of (10).
    C1 : ndarray, shape (p, n)
        Performance output of (11).
    D12 : ndarray, shape (p, m)
        Control feedthrough of (11).
    gamma : float, optional
        Fixed H∞ level (> 0); None minimizes γ.
    solver : str, optional
        A cvxpy SDP solver (default Clarabel).
    margin : float, optional
        Strictness margin: ``LMI ⪯ −margin·I``, ``Y ⪰ margin·I``.
    variant : {"general", "printed"}, optional
        ``"general"``: rows 4-5 of (13) merged into ``C1 V + D12 N`` against ``−γ I_p``;
        ``"printed"``: (13) as printed, only if ``D12ᵀ[C1 D12] = [0 I]``.
    backoff : float, optional
        With ``gamma=None``: minimize γ (phase 1; an ``optimal_inaccurate`` status is then
        accepted as an estimate), then solve the feasibility problem at
        ``(1 + backoff)·γ_min`` (phase 2), whose solution is the one returned and certified.
    solver_options : dict, optional
        Keyword arguments passed to ``cvxpy.Problem.solve``.

    Returns
    -------
    SynthesisResult
        ``lmi="theorem1"``; certified as described in the module notes.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite entries, a γ/margin/backoff that is not positive, an
        unknown variant or solver.
    SynthesisError
        If the solver does not return ``optimal`` (infeasible γ, inaccurate, …), V is singular,
        or the certificate fails; ``.status`` names the cause.
    """
    (A, B1, B2, C1, D12), gamma, margin, backoff, solver = _check_common(
        A, B1, B2, C1, D12, gamma, margin, backoff, solver
    )
    if variant not in ("general", "printed"):
        raise ValueError(f"variant must be 'general' or 'printed', got {variant!r}")
    if variant == "printed" and not _is_normalized(C1, D12):
        raise ValueError("variant='printed' needs D12ᵀ[C1 D12] = [0 I]; use variant='general'")
    import cvxpy as cp

    n, m = A.shape[0], B2.shape[1]

    def build(g_fixed: float | None) -> tuple[Any, tuple[Any, Any, Any], Any]:
        Y = cp.Variable((n, n), symmetric=True, name="Y")
        V = cp.Variable((n, n), name="V")
        N = cp.Variable((m, n), name="N")
        g = cp.Variable(name="gamma") if g_fixed is None else cp.Constant(g_fixed)
        M = cp.bmat(_theorem1_rows(A, B1, B2, C1, D12, Y, V, N, g, variant))
        M = 0.5 * (M + M.T)
        cons = [M << -margin * np.eye(M.shape[0]), Y >> margin * np.eye(n)]
        obj = cp.Minimize(g) if g_fixed is None else cp.Minimize(0)
        return cp.Problem(obj, cons), (Y, V, N), g

    (Y, V, N), g_val, status, elapsed, gamma_min, phase1 = _run(
        build, gamma, backoff, solver, solver_options, "theorem1"
    )
    Yv = 0.5 * (Y.value + Y.value.T)
    Vv, Nv = np.array(V.value), np.array(N.value)
    cond_V = float(np.linalg.cond(Vv))
    if not math.isfinite(cond_V) or cond_V > MAX_COND:
        raise SynthesisError(
            f"theorem1: V is singular (cond {cond_V:.3e})", "singular_V", gamma_estimate=g_val
        )
    K = np.linalg.solve(Vv.T, Nv.T).T
    M = np.block(_theorem1_rows(A, B1, B2, C1, D12, Yv, Vv, Nv, g_val, variant))
    return _finish(
        (A, B1, B2, C1, D12),
        K,
        M,
        Yv,
        Nv,
        Vv,
        gamma=g_val,
        margin=margin,
        lmi="theorem1",
        variant=variant,
        solver=solver,
        status=status,
        elapsed=elapsed,
        gamma_min=gamma_min,
        phase1=phase1,
    )


#: ``phase1_status`` of a BRL design whose γ_min is the Riccati bisection's (no LMI solve)
RICCATI_STATUS = "riccati_bisection"

#: ``status`` of a BRL design whose gain is the Riccati equation's central gain (no LMI solve)
RICCATI_GAIN_STATUS = "riccati"


def synthesize_brl(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    *,
    gamma: float | None = None,
    solver: str = "CLARABEL",
    margin: float = 1e-6,
    backoff: float | None = None,
    solver_options: dict[str, Any] | None = None,
) -> SynthesisResult:
    """H∞ state feedback from the bounded-real lemma, ``K = N Y⁻¹`` with ``Y = X⁻¹ > 0``.

    The LMI (see :func:`_brl_rows`) is necessary and sufficient for a state-feedback gain of
    level γ, so its infimum is the optimal state-feedback level
    (:func:`optimal_state_feedback_gamma`). That infimum is often reached only as ‖K‖ → ∞
    (it is for the Furuta model): minimizing γ over the LMI then ends ``optimal_inaccurate``
    and raises. With ``backoff``, γ_min is instead the exact infimum from
    :func:`optimal_state_feedback_gamma`, and the gain is the central one of the Riccati
    equation at ``(1 + backoff)·γ_min`` (:func:`riccati_state_feedback`; no LMI is solved:
    ``status`` and ``solver`` are ``"riccati"``, ``Y = γ X⁻¹``, ``N = K Y``, for which the
    BRL holds with equality, so ``lmi_max_eig`` ≈ 0 is reported but is not the
    certificate). The gain is accepted by :func:`certify` (Hurwitz, measured
    ‖T_zω‖∞ ≤ γ). A fixed ``gamma`` (or no backoff) solves the LMI. Same interface and
    result as :func:`synthesize`, with ``lmi="brl"``, ``V=None`` and ``cond_V=None``.

    Raises
    ------
    ValueError, SynthesisError
        As :func:`synthesize`; a singular Y gives ``status="singular_Y"``.
    """
    (A, B1, B2, C1, D12), gamma, margin, backoff, solver = _check_common(
        A, B1, B2, C1, D12, gamma, margin, backoff, solver
    )
    import cvxpy as cp

    n, m = A.shape[0], B2.shape[1]

    def build(g_fixed: float | None) -> tuple[Any, tuple[Any, Any], Any]:
        Y = cp.Variable((n, n), symmetric=True, name="Y")
        N = cp.Variable((m, n), name="N")
        g = cp.Variable(name="gamma") if g_fixed is None else cp.Constant(g_fixed)
        M = cp.bmat(_brl_rows(A, B1, B2, C1, D12, Y, N, g))
        M = 0.5 * (M + M.T)
        cons = [M << -margin * np.eye(M.shape[0]), Y >> margin * np.eye(n)]
        obj = cp.Minimize(g) if g_fixed is None else cp.Minimize(0)
        return cp.Problem(obj, cons), (Y, N), g

    if gamma is None and backoff is not None:
        # The BRL's infimum is reached only as ‖K‖ → ∞, so minimizing γ over the LMI ends
        # optimal_inaccurate (its γ ≈ 1.153 on the published model, vs. 1.1411). The
        # infimum itself is exact from the Riccati bisection, and the gain at the
        # backed-off level is the Riccati equation's central gain: unique, where the LMI's
        # is one point of a wide feasible set (it differed by 1.4e-4 between OpenBLAS
        # kernels). It is accepted by the independent checks of certify.
        start = time.perf_counter()
        riccati_min = optimal_state_feedback_gamma(A, B1, B2, C1, D12)
        gamma = (1.0 + backoff) * riccati_min
        K, X = riccati_state_feedback(A, B1, B2, C1, D12, gamma)
        elapsed = time.perf_counter() - start
        Yv = gamma * np.linalg.inv(X)  # the BRL's Y for this K (the LMI holds with equality)
        Yv = 0.5 * (Yv + Yv.T)
        Nv = K @ Yv
        M = np.block(_brl_rows(A, B1, B2, C1, D12, Yv, Nv, gamma))
        return _finish(
            (A, B1, B2, C1, D12),
            K,
            M,
            Yv,
            Nv,
            None,
            gamma=gamma,
            margin=margin,
            lmi="brl",
            variant="brl",
            solver="riccati",
            status=RICCATI_GAIN_STATUS,
            elapsed=elapsed,
            gamma_min=riccati_min,
            phase1=RICCATI_STATUS,
            lmi_certificate=False,
        )
    (Y, N), g_val, status, elapsed, gamma_min, phase1 = _run(
        build, gamma, backoff, solver, solver_options, "brl"
    )
    Yv = 0.5 * (Y.value + Y.value.T)
    Nv = np.array(N.value)
    cond_Y = float(np.linalg.cond(Yv))
    if not math.isfinite(cond_Y) or cond_Y > MAX_COND:
        raise SynthesisError(
            f"brl: Y is singular (cond {cond_Y:.3e})", "singular_Y", gamma_estimate=g_val
        )
    K = np.linalg.solve(Yv, Nv.T).T  # K = N Y⁻¹ (Y symmetric)
    M = np.block(_brl_rows(A, B1, B2, C1, D12, Yv, Nv, g_val))
    return _finish(
        (A, B1, B2, C1, D12),
        K,
        M,
        Yv,
        Nv,
        None,
        gamma=g_val,
        margin=margin,
        lmi="brl",
        variant="brl",
        solver=solver,
        status=status,
        elapsed=elapsed,
        gamma_min=gamma_min,
        phase1=phase1,
    )


def _finish(
    plant: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    K: np.ndarray,
    M: np.ndarray,
    Y: np.ndarray,
    N: np.ndarray,
    V: np.ndarray | None,
    *,
    gamma: float,
    margin: float,
    lmi: str,
    variant: str,
    solver: str,
    status: str,
    elapsed: float,
    gamma_min: float | None,
    phase1: str | None,
    lmi_certificate: bool = True,
) -> SynthesisResult:
    """Certify a solution (numeric LMI ``M``, Y > 0, :func:`certify`) and freeze it.

    With ``lmi_certificate=False`` (a Riccati gain, for which the LMI holds with equality)
    the largest eigenvalue of ``M`` is only reported; :func:`certify` is the certificate.
    """
    if lmi_certificate:
        lam = _check_lmi(M, margin, lmi, gamma)
    else:
        lam = float(np.max(np.linalg.eigvalsh(0.5 * (M + M.T))))
    if float(np.min(np.linalg.eigvalsh(Y))) < 0.5 * margin:
        raise SynthesisError(
            f"{lmi}: Y is not positive definite", "lmi_not_negative", gamma_estimate=gamma
        )
    arrays = [np.array(a, dtype=float) for a in (K, Y, N)]
    V = None if V is None else np.array(V, dtype=float)
    for a in [*arrays, V]:
        if a is not None:
            a.setflags(write=False)
    K, Y, N = arrays
    cert = certify(*plant, K, gamma)
    return SynthesisResult(
        K=K,
        gamma=float(gamma),
        status=status,
        solve_time=float(elapsed),
        lmi=lmi,
        solver=solver,
        variant=variant,
        margin=margin,
        lmi_max_eig=lam,
        closed_loop_poles=cert.closed_loop_poles,
        hinf_norm=cert.hinf_norm,
        cond_V=None if V is None else float(np.linalg.cond(V)),
        cond_Y=float(np.linalg.cond(Y)),
        Y=Y,
        N=N,
        V=V,
        gamma_min=gamma_min,
        phase1_status=phase1,
    )


def gain_level(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    K: np.ndarray,
    *,
    lmi: str = "theorem1",
    solver: str = "CLARABEL",
    margin: float = 1e-6,
    solver_options: dict[str, Any] | None = None,
) -> float:
    """Smallest γ that an LMI certifies for a *given* gain (analysis, not synthesis).

    With K fixed, ``N = K V`` (Theorem 1) or ``N = K Y`` (BRL) and the LMI is linear in the
    remaining variables and γ, which is minimized. For ``lmi="brl"`` the result is the
    closed-loop ``‖T_zω‖∞`` itself (the BRL is lossless for analysis), up to the margin and
    solver accuracy; for ``lmi="theorem1"`` it is the (larger) level that (13) can prove.

    Parameters
    ----------
    A, B1, B2, C1, D12 : ndarray
        The plant (10)-(11).
    K : ndarray, shape (m, n)
        State-feedback gain, ``u = +K x``.
    lmi : {"theorem1", "brl"}, optional
        Which LMI (Theorem 1 in its general form, or the BRL).
    solver, margin, solver_options
        As in :func:`synthesize`.

    Returns
    -------
    float
        The minimized γ.

    Raises
    ------
    ValueError
        On bad inputs.
    CertificateError
        ``status="not_stabilizing"`` if ``A + B2 K`` is not Hurwitz (checked before solving).
    SynthesisError
        If the solve does not end ``optimal``.
    """
    (A, B1, B2, C1, D12), _, margin, _, solver = _check_common(
        A, B1, B2, C1, D12, None, margin, None, solver
    )
    K = as_matrix(K, "K", (B2.shape[1], A.shape[0]))
    if lmi not in ("theorem1", "brl"):
        raise ValueError(f"lmi must be 'theorem1' or 'brl', got {lmi!r}")
    abscissa = float(np.max(np.linalg.eigvals(A + B2 @ K).real))
    if abscissa >= 0.0:  # both LMIs are infeasible; do not leave that to the solver
        raise CertificateError(
            f"gain_level: A + B2 K is not Hurwitz (spectral abscissa {abscissa:.4g} 1/s)",
            "not_stabilizing",
        )
    import cvxpy as cp

    n = A.shape[0]
    Y = cp.Variable((n, n), symmetric=True, name="Y")
    g = cp.Variable(name="gamma")
    if lmi == "theorem1":
        V = cp.Variable((n, n), name="V")
        rows = _theorem1_rows(A, B1, B2, C1, D12, Y, V, K @ V, g, "general")
    else:
        rows = _brl_rows(A, B1, B2, C1, D12, Y, K @ Y, g)
    M = cp.bmat(rows)
    M = 0.5 * (M + M.T)
    prob = cp.Problem(cp.Minimize(g), [M << -margin * np.eye(M.shape[0]), Y >> margin * np.eye(n)])
    status, _ = _solve(prob, solver, solver_options)
    if status != cp.OPTIMAL:
        raise SynthesisError(f"gain_level ({lmi}): status {status!r}", status)
    assert g.value is not None  # cvxpy sets every value of an OPTIMAL problem
    return float(g.value)


def optimal_state_feedback_gamma(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    *,
    rtol: float = 1e-6,
) -> float:
    """Infimum of ``‖T_zω‖∞`` over stabilizing state feedbacks, by Riccati bisection.

    Independent of any LMI solver. With ``R = D12ᵀD12`` (D12 of full column rank),
    ``S = C1ᵀD12``, ``Ā = A − B2 R⁻¹ Sᵀ`` and ``Q = C1ᵀ(I − D12 R⁻¹ D12ᵀ)C1``, the level γ is
    achievable iff the Hamiltonian ``[[Ā, B1B1ᵀ/γ² − B2R⁻¹B2ᵀ], [−Q, −Āᵀ]]`` has no
    imaginary-axis eigenvalue and its stable invariant subspace ``[X1; X2]`` has X1
    invertible with ``X = X2 X1⁻¹ ⪰ 0`` (Doyle, Glover, Khargonekar & Francis 1989, the
    full-information case). γ is bisected geometrically.

    Parameters
    ----------
    A, B1, B2, C1, D12 : ndarray
        The plant (10)-(11).
    rtol : float, optional
        Relative width of the final bracket; the upper (achievable) end is returned.

    Returns
    -------
    float
        The infimal level γ (dimensionless for the paper's scaling), within ``rtol`` above.

    Raises
    ------
    ValueError
        On bad inputs, a rank-deficient D12, or if no γ up to 1e12 is achievable (for example
        (A, B2) not stabilizable).
    """
    A, B1, B2, C1, D12 = check_synthesis_data(A, B1, B2, C1, D12)
    rtol = check_positive(rtol, "rtol")
    Abar, B1B1, G2, Q, _, _ = _riccati_data(A, B1, B2, C1, D12)

    def achievable(g: float) -> bool:
        return _riccati_solution(Abar, B1B1, G2, Q, g) is not None

    hi = 1.0
    while not achievable(hi):
        hi *= 2.0
        if hi > 1e12:
            raise ValueError("no level γ ≤ 1e12 is achievable: is (A, B2) stabilizable?")
    lo = hi
    while achievable(lo):
        lo *= 0.5
        if lo < 1e-12 * hi:
            return lo
    while hi / lo > 1.0 + rtol:
        mid = math.sqrt(hi * lo)
        if achievable(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _riccati_data(
    A: np.ndarray, B1: np.ndarray, B2: np.ndarray, C1: np.ndarray, D12: np.ndarray
) -> tuple[np.ndarray, ...]:
    """(Ā, B1B1ᵀ, B2R⁻¹B2ᵀ, Q, R, S) of the full-information H∞ Riccati equation (see
    :func:`optimal_state_feedback_gamma`); ValueError if D12 is rank deficient."""
    R = D12.T @ D12
    if np.linalg.matrix_rank(R) < R.shape[0]:
        raise ValueError("D12 must have full column rank (regular problem)")
    S = C1.T @ D12
    Abar = A - B2 @ np.linalg.solve(R, S.T)
    Q = C1.T @ C1 - S @ np.linalg.solve(R, S.T)
    Q = 0.5 * (Q + Q.T)
    G2 = B2 @ np.linalg.solve(R, B2.T)
    return Abar, B1 @ B1.T, G2, Q, R, S


def _riccati_solution(
    Abar: np.ndarray, B1B1: np.ndarray, G2: np.ndarray, Q: np.ndarray, g: float
) -> np.ndarray | None:
    """The stabilizing solution X ⪰ 0 of ``ĀᵀX + XĀ + X(B1B1ᵀ/γ² − B2R⁻¹B2ᵀ)X + Q = 0``,
    from the stable invariant subspace of its Hamiltonian (ordered real Schur form, unique),
    or None when there is none (γ not achievable)."""
    from scipy.linalg import schur

    n = Abar.shape[0]
    H = np.block([[Abar, B1B1 / g**2 - G2], [-Q, -Abar.T]])
    lam = np.linalg.eigvals(H)
    if np.min(np.abs(lam.real)) <= 1e-9 * max(1.0, float(np.linalg.norm(H, 1))):
        return None
    _, U, sdim = schur(H, sort="lhp")
    if sdim != n:
        return None
    X1, X2 = U[:n, :n], U[n:, :n]
    if np.linalg.cond(X1) > MAX_COND:
        return None
    X = np.linalg.solve(X1.T, X2.T).T
    X = 0.5 * (X + X.T)
    if np.min(np.linalg.eigvalsh(X)) < -1e-9 * max(1.0, float(np.linalg.norm(X, 2))):
        return None
    return X


def riccati_state_feedback(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    gamma: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The central H∞ state-feedback gain at level γ and its Riccati solution (K, X).

    ``K = −R⁻¹(B2ᵀX + Sᵀ)`` with X the stabilizing solution of the Riccati equation of
    :func:`optimal_state_feedback_gamma` (Doyle, Glover, Khargonekar & Francis 1989). Unlike
    an LMI solution, which is one point of a feasible set, it is unique, and computed without
    a solver (so it does not depend on the BLAS kernel beyond rounding).

    Raises
    ------
    SynthesisError
        ``status="infeasible"`` if the equation has no stabilizing solution X ⪰ 0 (γ below
        the infimum).
    ValueError
        On bad inputs.
    """
    A, B1, B2, C1, D12 = check_synthesis_data(A, B1, B2, C1, D12)
    g = check_positive(gamma, "gamma")
    Abar, B1B1, G2, Q, R, S = _riccati_data(A, B1, B2, C1, D12)
    X = _riccati_solution(Abar, B1B1, G2, Q, g)
    if X is None:
        raise SynthesisError(
            f"brl: no stabilizing H∞ Riccati solution at γ = {g:.6g}",
            "infeasible",
            gamma_estimate=g,
        )
    return -np.linalg.solve(R, B2.T @ X + S.T), X
