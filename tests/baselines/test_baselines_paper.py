"""The paper's constants (section 5.2, eqs. (11), (15), (16)) and its published gain."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.paper import (
    PAPER_C1,
    PAPER_COMPENSATOR_A,
    PAPER_COMPENSATOR_B,
    PAPER_D12,
    PAPER_GAMMA,
    PAPER_K,
    PAPER_SCALE,
)
from furuta_gym.linear import PUBLISHED_A, PUBLISHED_B2


def test_published_gain_stabilizes_published_model() -> None:
    poles = np.sort(np.linalg.eigvals(PUBLISHED_A + PUBLISHED_B2 @ PAPER_K).real)
    np.testing.assert_allclose(poles, [-97.5, -6.0, -2.8], atol=0.06)
    assert np.all(np.abs(np.linalg.eigvals(PUBLISHED_A + PUBLISHED_B2 @ PAPER_K).imag) < 1e-9)


def test_open_loop_is_unstable() -> None:
    # The upright pendulum: the published A has a pole in the right half plane.
    assert np.max(np.linalg.eigvals(PUBLISHED_A).real) > 5.0


def test_shapes_and_values() -> None:
    assert PAPER_K.shape == (1, 3)
    assert PAPER_C1.shape == (4, 3)
    assert PAPER_D12.shape == (4, 1)
    np.testing.assert_array_equal(PAPER_C1[:3], 0.1 * np.eye(3))
    np.testing.assert_array_equal(PAPER_C1[3], 0.0)
    np.testing.assert_array_equal(PAPER_D12.ravel(), [0, 0, 0, 1])
    assert PAPER_GAMMA == 4.9139
    assert PAPER_SCALE == 0.3


def test_hinf_assumption_holds() -> None:
    # D12ᵀ [C1 D12] = [0 I], used by the proof of Theorem 1.
    np.testing.assert_array_equal(PAPER_D12.T @ np.hstack([PAPER_C1, PAPER_D12]), [[0, 0, 0, 1]])


def test_compensator_is_half_velocity_at_low_frequency() -> None:
    # ṗ = A p + B θ  =>  ṗ/θ̇ = B / (s − A), which is 0.5 at s = 0 and rolls off at 10 rad/s.
    def ratio(w: float) -> complex:
        return PAPER_COMPENSATOR_B / (1j * w - PAPER_COMPENSATOR_A)

    assert ratio(0.0) == pytest.approx(0.5)
    assert abs(ratio(10.0)) == pytest.approx(0.5 / np.sqrt(2.0))


@pytest.mark.parametrize("arr", [PAPER_K, PAPER_C1, PAPER_D12])
def test_constants_are_read_only(arr: np.ndarray) -> None:
    with pytest.raises(ValueError, match="read-only"):
        arr[0, 0] = 1.0
