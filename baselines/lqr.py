"""Continuous-time LQR state feedback, a classical baseline next to the H∞ designs.

Minimizes ``J = ∫ (xᵀ Q x + uᵀ R u) dt`` for ``ẋ = A x + B u``. The gain is returned in the
paper's sign convention ``u = +K x`` (eq. (15)), i.e. ``K = −R⁻¹ Bᵀ P`` with P the stabilizing
solution of ``Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q = 0``.
"""

from __future__ import annotations

import numpy as np

from baselines._checks import as_matrix

__all__ = ["DEFAULT_Q_WEIGHT", "lqr_gain"]

#: Default state weight per state, ``Q = 0.01·I``: the ``C1ᵀC1`` of eq. (11) (0.1² per state).
DEFAULT_Q_WEIGHT = 0.01


def lqr_gain(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray | None = None,
    R: np.ndarray | None = None,
) -> np.ndarray:
    """LQR gain ``K`` (``u = +K x``) from the continuous algebraic Riccati equation.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix (1/s); for the Furuta model the reduced ``x = [θ̇1, θ2, θ̇2]`` of (10).
    B : ndarray, shape (n, m)
        Input matrix (B2 of (10), per N·m).
    Q : ndarray, shape (n, n), optional
        Symmetric positive semi-definite state weight. Default ``0.01·I``, which is
        ``C1ᵀC1`` of (11): with the default R, the cost integrand is ``zᵀz`` of the H∞ design.
    R : ndarray, shape (m, m), optional
        Symmetric positive definite input weight (per (N·m)²). Default ``I`` (= ``D12ᵀD12``).

    Returns
    -------
    ndarray, shape (m, n)
        ``K = −R⁻¹ Bᵀ P``; ``A + B K`` is Hurwitz.

    Raises
    ------
    ValueError
        On wrong shapes, non-finite entries, a Q that is not symmetric PSD or an R that is not
        symmetric PD, or if there is no stabilizing solution ((A, B) not stabilizable, or
        (Q, A) with an unobservable mode on the imaginary axis).
    """
    from scipy.linalg import solve_continuous_are

    A = as_matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n) or n == 0:
        raise ValueError(f"A must be square and non-empty, got shape {A.shape}")
    B = as_matrix(B, "B", (n, None))
    m = B.shape[1]
    if m == 0:
        raise ValueError("B needs at least one column")
    Q = DEFAULT_Q_WEIGHT * np.eye(n) if Q is None else as_matrix(Q, "Q", (n, n))
    R = np.eye(m) if R is None else as_matrix(R, "R", (m, m))
    for name, W in (("Q", Q), ("R", R)):
        if not np.allclose(W, W.T, rtol=1e-10, atol=1e-12 * max(1.0, np.abs(W).max())):
            raise ValueError(f"{name} must be symmetric")
    Q = 0.5 * (Q + Q.T)
    R = 0.5 * (R + R.T)
    if np.min(np.linalg.eigvalsh(Q)) < -1e-12 * max(1.0, np.abs(Q).max()):
        raise ValueError("Q must be positive semi-definite")
    if np.min(np.linalg.eigvalsh(R)) <= 0.0:
        raise ValueError("R must be positive definite")
    try:
        P = solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(
            f"no stabilizing Riccati solution ((A, B) not stabilizable, or (Q, A) has an "
            f"unobservable mode on the imaginary axis): {exc}"
        ) from exc
    K = -np.linalg.solve(R, B.T @ P)
    if not np.all(np.isfinite(K)) or np.max(np.linalg.eigvals(A + B @ K).real) >= 0.0:
        raise ValueError("the Riccati solution does not stabilize A + B K")
    return K
