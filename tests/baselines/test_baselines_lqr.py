"""LQR baseline: closed form, optimality against the paper's gain, input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

from baselines.lqr import DEFAULT_Q_WEIGHT, lqr_gain
from baselines.paper import PAPER_K
from furuta_gym.linear import published_model


@pytest.mark.parametrize(("a", "b", "q", "r"), [(1.0, 1.0, 1.0, 1.0), (-2.0, 3.0, 0.5, 4.0)])
def test_scalar_closed_form(a: float, b: float, q: float, r: float) -> None:
    # 2aP − P²b²/r + q = 0  =>  K = −bP/r = −(a + √(a² + b²q/r))/b.
    K = lqr_gain([[a]], [[b]], [[q]], [[r]])
    assert K[0, 0] == pytest.approx(-(a + math.sqrt(a * a + b * b * q / r)) / b, rel=1e-10)


def cost_matrix(A, B, K, Q, R) -> np.ndarray:
    """P_K with (A+BK)ᵀP + P(A+BK) + Q + KᵀRK = 0: cost x0ᵀ P_K x0 of the gain K."""
    Acl = A + B @ K
    return solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))


def test_published_model_lqr_is_stabilizing_and_optimal() -> None:
    A, _, B2 = published_model()
    K = lqr_gain(A, B2)
    print(f"\nLQR gain (Q = 0.01 I, R = 1) on the published model: {K}")
    assert K.shape == (1, 3)
    assert np.max(np.linalg.eigvals(A + B2 @ K).real) < 0
    Q, R = DEFAULT_Q_WEIGHT * np.eye(3), np.eye(1)
    P_lqr = cost_matrix(A, B2, K, Q, R)
    P_paper = cost_matrix(A, B2, PAPER_K, Q, R)
    # Optimal for every initial state: P_paper − P_lqr ⪰ 0, and strictly larger somewhere.
    assert np.min(np.linalg.eigvalsh(P_paper - P_lqr)) >= -1e-9 * np.abs(P_lqr).max()
    assert np.trace(P_paper) > np.trace(P_lqr)


def test_default_weights() -> None:
    A, _, B2 = published_model()
    np.testing.assert_allclose(lqr_gain(A, B2), lqr_gain(A, B2, 0.01 * np.eye(3), [[1.0]]))
    assert not np.allclose(lqr_gain(A, B2), lqr_gain(A, B2, np.eye(3), [[1.0]]))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.eye(2), [[1.0], [1.0]], [[1.0, 2.0], [0.0, 1.0]]), "symmetric"),
        ((np.eye(2), [[1.0], [1.0]], -np.eye(2)), "semi-definite"),
        ((np.eye(2), [[1.0], [1.0]], None, [[0.0]]), "positive definite"),
        ((np.eye(2), [[1.0], [1.0]], np.eye(3)), "Q has shape"),
        ((np.eye(2), [[1.0]]), "B has shape"),
        (([[np.nan, 0.0], [0.0, 1.0]], [[1.0], [1.0]]), "non-finite"),
        ((np.eye(2), [[1.0], [0.0]]), "stabiliz"),
    ],
)
def test_bad_inputs(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        lqr_gain(*args)
