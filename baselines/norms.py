"""H∞ norms of continuous-time LTI systems, and the state-feedback closed loop.

For ``G(s) = C (sI − A)⁻¹ B + D``, ``‖G‖∞ = sup_ω σ̄(G(jω))``, the largest singular value
over the imaginary axis. Two independent ways to compute it are given:

* :func:`hinf_norm` -- Hamiltonian-matrix iteration in the style of Boyd–Balakrishnan (1990)
  and Bruinsma–Steinbuch (1990): for ``γ > σ̄(D)``, γ is a singular value of ``G(jω)``
  exactly when ``jω`` is an eigenvalue of the Hamiltonian ``H(γ)`` (see :func:`_hamiltonian`),
  so ``H(γ)`` has imaginary-axis eigenvalues iff ``γ < ‖G‖∞`` (for a stable A). Accurate to a
  chosen relative tolerance.
* :func:`hinf_norm_sweep` -- a dense log-frequency sweep of σ̄(G(jω)). A lower bound, used as
  a cross-check.

:func:`hinf_norm_discrete` gives the norm of a discrete-time system (``sup`` over the unit
circle) through the bilinear map ``z = (1 + s)/(1 − s)``, which preserves it, and
:func:`hinf_norm`.

:func:`closed_loop` forms the closed loop ω → z of the plant (10)-(11) under ``u = K x``.
"""

from __future__ import annotations

import math

import numpy as np

from baselines._checks import as_matrix, check_positive, check_state_space, check_synthesis_data

__all__ = ["closed_loop", "hinf_norm", "hinf_norm_discrete", "hinf_norm_sweep"]

_MAX_ITER = 200


def _freq_response(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, omega: np.ndarray
) -> np.ndarray:
    """``G(jω)`` for every ω (rad/s) of a 1-D array: shape (len(omega), p, q)."""
    n = A.shape[0]
    eye = np.eye(n)
    lhs = 1j * omega[:, None, None] * eye[None, :, :] - A[None, :, :]
    rhs = np.broadcast_to(B.astype(complex), (omega.size, *B.shape))
    return C[None, :, :] @ np.linalg.solve(lhs, rhs) + D[None, :, :]


def _sigma_max(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, omega: np.ndarray
) -> np.ndarray:
    """σ̄(G(jω)) for every ω of a 1-D array, in chunks (bounded memory)."""
    out = np.empty(omega.size)
    chunk = max(1, 2_000_000 // max(1, A.shape[0] ** 2))
    for start in range(0, omega.size, chunk):
        sl = slice(start, start + chunk)
        out[sl] = np.linalg.svd(_freq_response(A, B, C, D, omega[sl]), compute_uv=False)[:, 0]
    return out


def _hamiltonian(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, gamma: float
) -> np.ndarray:
    """The Hamiltonian ``H(γ)`` of ``(A, B, C, D)``, for ``γ > σ̄(D)``.

    With ``R = γ² I − DᵀD`` and ``Ā = A + B R⁻¹ Dᵀ C``::

        H(γ) = [[ Ā,                        B R⁻¹ Bᵀ ],
                [ −Cᵀ (I + D R⁻¹ Dᵀ) C,    −Āᵀ     ]]

    ``jω`` is an eigenvalue of ``H(γ)`` iff γ is a singular value of ``G(jω)``.
    """
    q = B.shape[1]
    p = C.shape[0]
    R = gamma**2 * np.eye(q) - D.T @ D
    Rinv_Dt_C = np.linalg.solve(R, D.T @ C)
    Rinv_Bt = np.linalg.solve(R, B.T)
    Abar = A + B @ Rinv_Dt_C
    W = C.T @ (np.eye(p) + D @ np.linalg.solve(R, D.T)) @ C
    return np.block([[Abar, B @ Rinv_Bt], [-W, -Abar.T]])


def _crossings(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, gamma: float, rtol: float
) -> np.ndarray:
    """Frequencies ω ≥ 0 (rad/s) at which γ is a singular value of G(jω).

    Candidates are the eigenvalues of ``H(γ)`` whose real part is below
    ``1e-6·max(1, ‖H‖₁)`` (loose on purpose); each is then verified on ``G`` itself: a
    candidate ω is kept only if some singular value of ``G(jω)`` is within ``rtol/2·γ`` of γ.
    Spurious candidates are thereby dropped, and a near-imaginary eigenvalue that passes the
    check is harmless (it is only used to pick frequencies at which to evaluate σ̄).
    """
    H = _hamiltonian(A, B, C, D, gamma)
    lam = np.linalg.eigvals(H)
    tol = 1e-6 * max(1.0, float(np.linalg.norm(H, 1)))
    cand = np.unique(np.round(np.abs(lam[np.abs(lam.real) <= tol].imag), 12))
    if cand.size == 0:
        return cand
    sv = np.linalg.svd(_freq_response(A, B, C, D, cand), compute_uv=False)
    keep = np.min(np.abs(sv - gamma), axis=1) <= 0.5 * rtol * gamma
    return cand[keep]


def hinf_norm(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray | None = None,
    *,
    rtol: float = 1e-6,
) -> float:
    """H∞ norm of the continuous-time system ``G(s) = C (sI − A)⁻¹ B + D``.

    Hamiltonian iteration in the style of Bruinsma & Steinbuch (1990), "A fast algorithm to
    compute the H∞-norm of a transfer function matrix", Syst. Control Lett. 14: a lower bound
    ``γ_lb`` (always a value of σ̄(G(jω)) actually attained) is raised until the Hamiltonian
    ``H((1 + 2·rtol)·γ_lb)`` has no imaginary-axis eigenvalue, which proves
    ``‖G‖∞ ≤ (1 + 2·rtol)·γ_lb``. Each step evaluates σ̄ at the midpoints of the imaginary-axis
    crossings, so the convergence is quadratic near the peak.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix (1/s).
    B : ndarray, shape (n, q)
        Input matrix.
    C : ndarray, shape (p, n)
        Output matrix.
    D : ndarray, shape (p, q), optional
        Feedthrough; zero when omitted.
    rtol : float, optional
        Relative accuracy, ``0 < rtol < 0.1``. The value returned, ``(1 + rtol)·γ_lb``, is
        within ``rtol`` (relative) of the true norm.

    Returns
    -------
    float
        ``‖G‖∞`` (units of output per unit of input). ``math.inf`` when A is not Hurwitz (some
        eigenvalue has a real part ≥ 0) -- even if that mode is uncontrollable or unobservable:
        the norm is that of the internally stable system, and an unstable closed loop has none.
        ``0.0`` when G is identically zero (every Markov parameter ``D, CB, CAB, …`` is zero).

    Raises
    ------
    ValueError
        On inconsistent shapes, non-finite entries or an ``rtol`` out of range.
    RuntimeError
        If the iteration does not converge in 200 steps (not observed in practice).
    """
    A, B, C, D = check_state_space(A, B, C, D)
    rtol = check_positive(rtol, "rtol")
    if rtol >= 0.1:
        raise ValueError(f"rtol must be < 0.1, got {rtol!r}")
    n = A.shape[0]
    d_norm = float(np.linalg.norm(D, 2))
    if n == 0:
        return d_norm
    poles = np.linalg.eigvals(A)
    if np.max(poles.real) >= 0.0:
        return math.inf

    # G ≡ D (a constant) iff every Markov parameter C A^k B, k < n, is zero; A is scaled by
    # its norm so the test is relative and cannot overflow.
    a_scale = max(1.0, float(np.linalg.norm(A, 1)))
    ref = float(np.linalg.norm(B) * np.linalg.norm(C))
    Ak_B, markov = B, 0.0
    for _ in range(n):
        markov = max(markov, float(np.linalg.norm(C @ Ak_B)))
        Ak_B = (A / a_scale) @ Ak_B
    if markov <= 1e-14 * ref:
        return d_norm

    # Initial lower bound: ω = 0, the pole magnitudes and a log grid spanning them.
    mags = np.abs(poles)
    lo = max(float(np.min(mags[mags > 0], initial=1.0)), 1e-12)
    hi = max(float(np.max(mags)), lo)
    grid = np.concatenate(
        [[0.0], mags, np.logspace(np.log10(lo) - 2, np.log10(hi) + 2, max(64, 4 * n + 8))]
    )
    gamma_lb = max(d_norm, float(np.max(_sigma_max(A, B, C, D, grid))))
    if gamma_lb == 0.0:
        return 0.0

    for _ in range(_MAX_ITER):
        gamma = (1.0 + 2.0 * rtol) * gamma_lb
        omega = _crossings(A, B, C, D, gamma, rtol)
        if omega.size == 0:
            return (1.0 + rtol) * gamma_lb
        both = np.sort(np.concatenate([-omega, omega]))
        test = np.abs(np.concatenate([0.5 * (both[:-1] + both[1:]), omega]))
        gamma_lb = max(gamma_lb, float(np.max(_sigma_max(A, B, C, D, test))))
    raise RuntimeError(f"hinf_norm did not converge in {_MAX_ITER} iterations (rtol={rtol})")


def hinf_norm_discrete(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray | None = None,
    *,
    rtol: float = 1e-6,
) -> float:
    """H∞ norm of the discrete-time system ``G(z) = C (zI − A)⁻¹ B + D``: ``sup_θ σ̄(G(e^{jθ}))``.

    The bilinear map ``z = (1 + s)/(1 − s)`` takes the unit circle onto the imaginary axis
    and the unit disk onto the left half-plane, so ``G(z)`` and the continuous-time system

        ``Ac = (A + I)⁻¹ (A − I)``,  ``Bc = √2 (A + I)⁻¹ B``,
        ``Cc = √2 C (A + I)⁻¹``,     ``Dc = D − C (A + I)⁻¹ B``

    have the same peak gain; :func:`hinf_norm` then computes it.

    Parameters
    ----------
    A, B, C, D : ndarray
        The system, shapes (n, n), (n, q), (p, n), (p, q); D zero when omitted.
    rtol : float, optional
        Relative accuracy, as in :func:`hinf_norm`.

    Returns
    -------
    float
        ``‖G‖∞``; ``math.inf`` when A has an eigenvalue on or outside the unit circle.

    Raises
    ------
    ValueError
        On inconsistent shapes or non-finite entries.
    """
    A, B, C, D = check_state_space(A, B, C, D)
    n = A.shape[0]
    if n == 0:
        return float(np.linalg.norm(D, 2))
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return math.inf
    eye = np.eye(n)
    inv_B = np.linalg.solve(A + eye, B)
    Ac = np.linalg.solve(A + eye, A - eye)
    Cc = math.sqrt(2.0) * np.linalg.solve((A + eye).T, C.T).T
    return hinf_norm(Ac, math.sqrt(2.0) * inv_B, Cc, D - C @ inv_B, rtol=rtol)


def hinf_norm_sweep(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray | None = None,
    *,
    n: int = 20000,
    omega_min: float | None = None,
    omega_max: float | None = None,
) -> float:
    """H∞ norm by a dense log-frequency sweep of σ̄(G(jω)): an independent cross-check.

    σ̄ is evaluated at ``n`` log-spaced frequencies between ``omega_min`` and ``omega_max``,
    plus ω = 0 and the pole magnitudes; ``σ̄(D)`` (the limit ω → ∞) is included. The result is
    a lower bound of ``‖G‖∞`` that can miss a very sharp resonance peak between grid points.

    Parameters
    ----------
    A, B, C, D : ndarray
        The system, as in :func:`hinf_norm`.
    n : int, optional
        Number of frequencies of the sweep (≥ 2).
    omega_min, omega_max : float, optional
        Sweep range (rad/s). Defaults: the smallest pole magnitude / 1e3 and the largest
        × 1e3 (at least 1e-3 and 1e3 rad/s respectively).

    Returns
    -------
    float
        ``max σ̄(G(jω))`` over the sweep; ``math.inf`` when A is not Hurwitz.

    Raises
    ------
    ValueError
        On inconsistent shapes, non-finite entries or a bad sweep specification.
    """
    A, B, C, D = check_state_space(A, B, C, D)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n must be an integer ≥ 2, got {n!r}")
    d_norm = float(np.linalg.norm(D, 2))
    if A.shape[0] == 0:
        return d_norm
    poles = np.linalg.eigvals(A)
    if np.max(poles.real) >= 0.0:
        return math.inf
    mags = np.abs(poles)
    if omega_min is None:
        omega_min = min(1e-3, float(np.min(mags[mags > 0], initial=1.0)) / 1e3)
    if omega_max is None:
        omega_max = max(1e3, float(np.max(mags)) * 1e3)
    omega_min = check_positive(omega_min, "omega_min")
    omega_max = check_positive(omega_max, "omega_max")
    if omega_max <= omega_min:
        raise ValueError(f"omega_max ({omega_max}) must exceed omega_min ({omega_min})")
    omega = np.concatenate(
        [[0.0], mags, np.logspace(np.log10(omega_min), np.log10(omega_max), int(n))]
    )
    return max(d_norm, float(np.max(_sigma_max(A, B, C, D, omega))))


def closed_loop(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C1: np.ndarray,
    D12: np.ndarray,
    K: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed loop ω → z of the plant (10)-(11) under the state feedback ``u = K x``.

    ``ẋ = A x + B1 ω + B2 u``, ``z = C1 x + D12 u`` and ``u = K x`` give::

        ẋ = (A + B2 K) x + B1 ω,   z = (C1 + D12 K) x      (D11 = 0)

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B1 : ndarray, shape (n, q)
        Perturbation input.
    B2 : ndarray, shape (n, m)
        Control input.
    C1 : ndarray, shape (p, n)
    D12 : ndarray, shape (p, m)
    K : ndarray, shape (m, n)
        State-feedback gain, ``u = +K x``.

    Returns
    -------
    Acl, Bcl, Ccl, Dcl : ndarray
        ``A + B2 K`` (n×n), ``B1`` (n×q), ``C1 + D12 K`` (p×n) and zeros (p×q).

    Raises
    ------
    ValueError
        On inconsistent shapes or non-finite entries.
    """
    A, B1, B2, C1, D12 = check_synthesis_data(A, B1, B2, C1, D12)
    K = as_matrix(K, "K", (B2.shape[1], A.shape[0]))
    return A + B2 @ K, B1, C1 + D12 @ K, np.zeros((C1.shape[0], B1.shape[1]))
