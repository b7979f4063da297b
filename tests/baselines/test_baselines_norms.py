"""H∞ norms: Hamiltonian iteration against closed forms and a frequency sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.norms import closed_loop, hinf_norm, hinf_norm_sweep
from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
from furuta_gym.linear import published_model


def second_order(zeta: float, w0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w0² / (s² + 2ζ w0 s + w0²)."""
    A = np.array([[0.0, 1.0], [-(w0**2), -2.0 * zeta * w0]])
    return A, np.array([[0.0], [w0**2]]), np.array([[1.0, 0.0]])


@pytest.mark.parametrize("a", [0.1, 2.0, 50.0])
def test_first_order(a: float) -> None:
    # 1/(s + a): peak 1/a at ω = 0.
    assert hinf_norm([[-a]], [[1.0]], [[1.0]]) == pytest.approx(1.0 / a, rel=2e-6)


@pytest.mark.parametrize("zeta", [0.005, 0.05, 0.3, 0.9])
@pytest.mark.parametrize("w0", [0.7, 30.0])
def test_second_order_resonance(zeta: float, w0: float) -> None:
    # Resonant peak 1/(2ζ√(1−ζ²)) for ζ < 1/√2; otherwise the DC gain 1.
    expected = 1.0 / (2 * zeta * math.sqrt(1 - zeta**2)) if zeta < 1 / math.sqrt(2) else 1.0
    assert hinf_norm(*second_order(zeta, w0)) == pytest.approx(expected, rel=2e-6)


def test_very_sharp_peak() -> None:
    # ζ = 1e-4: the peak is 5000 and ~3e-4 rad/s wide; the sweep can only approach it from below.
    A, B, C = second_order(1e-4, 3.3)
    exact = 1.0 / (2e-4 * math.sqrt(1 - 1e-8))
    assert hinf_norm(A, B, C) == pytest.approx(exact, rel=2e-6)
    assert hinf_norm_sweep(A, B, C, n=200) <= exact * (1 + 1e-9)


@pytest.mark.parametrize(("d", "expected"), [(0.5, 1.5), (-2.0, 2.0), (0.0, 1.0)])
def test_feedthrough(d: float, expected: float) -> None:
    # 1/(s+1) + d: the peak is at ω = 0 for d ≥ 0, at ω → ∞ (|d|) for d = −2.
    assert hinf_norm([[-1.0]], [[1.0]], [[1.0]], [[d]]) == pytest.approx(expected, rel=2e-6)


def test_mimo_diagonal() -> None:
    # diag(1/(s+1), 2/(s+3), 3/(s+10)): max of the channel peaks, 1.
    A = np.diag([-1.0, -3.0, -10.0])
    C = np.diag([1.0, 2.0, 3.0])
    assert hinf_norm(A, np.eye(3), C) == pytest.approx(1.0, rel=2e-6)


@pytest.mark.parametrize("A", [[[1.0]], [[0.0]], [[0.0, 1.0], [-4.0, 0.0]]])
def test_unstable_or_marginal_is_infinite(A: list) -> None:
    n = len(A)
    B, C = np.ones((n, 1)), np.ones((1, n))
    assert hinf_norm(A, B, C) == math.inf
    assert hinf_norm_sweep(A, B, C) == math.inf


def test_unstable_uncontrollable_mode_is_still_infinite() -> None:
    assert hinf_norm(np.diag([-1.0, 2.0]), [[1.0], [0.0]], [[1.0, 1.0]]) == math.inf


def test_zero_system() -> None:
    A = np.diag([-1.0, -2.0])
    assert hinf_norm(A, [[1.0], [0.0]], [[0.0, 1.0]]) == 0.0
    assert hinf_norm(A, [[1.0], [0.0]], [[0.0, 1.0]], [[0.25]]) == pytest.approx(0.25)


@pytest.mark.parametrize("seed", range(8))
def test_against_sweep_on_random_systems(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, p, q = rng.integers(1, 7), rng.integers(1, 4), rng.integers(1, 4)
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    B, C = rng.normal(size=(n, q)), rng.normal(size=(p, n))
    D = rng.normal(size=(p, q)) if seed % 2 else None
    exact = hinf_norm(A, B, C, D, rtol=1e-9)
    sweep = hinf_norm_sweep(A, B, C, D)
    # The sweep is a lower bound and, with 20000 points, within 1e-4 here.
    assert sweep <= exact * (1 + 1e-9)
    assert sweep >= exact * (1 - 1e-4)


def test_rtol_controls_accuracy() -> None:
    A, B, C = second_order(0.02, 5.0)
    fine = hinf_norm(A, B, C, rtol=1e-10)
    coarse = hinf_norm(A, B, C, rtol=1e-2)
    assert abs(coarse - fine) <= 1e-2 * fine
    assert fine == pytest.approx(1.0 / (0.04 * math.sqrt(1 - 4e-4)), rel=1e-9)


def test_closed_loop_matrices() -> None:
    A, B1, B2 = published_model()
    Acl, Bcl, Ccl, Dcl = closed_loop(A, B1, B2, PAPER_C1, PAPER_D12, PAPER_K)
    np.testing.assert_allclose(Acl, A + B2 @ PAPER_K)
    np.testing.assert_array_equal(Bcl, B1)
    np.testing.assert_allclose(Ccl[:3], 0.1 * np.eye(3))
    np.testing.assert_allclose(Ccl[3], PAPER_K[0])
    assert Dcl.shape == (4, 2)
    assert not Dcl.any()


def test_paper_gain_closed_loop_norm_is_within_published_gamma() -> None:
    cl = closed_loop(*published_model(), PAPER_C1, PAPER_D12, PAPER_K)
    norm = hinf_norm(*cl, rtol=1e-9)
    print(f"\n‖T_zω‖∞ of the paper's K on the published model: {norm:.6f}")
    assert norm <= PAPER_GAMMA
    assert norm == pytest.approx(2.9025, abs=5e-4)
    assert hinf_norm_sweep(*cl) == pytest.approx(norm, rel=1e-5)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([[-1.0, 0.0]], [[1.0]], [[1.0]]), "square"),
        (([[-1.0]], [[1.0], [1.0]], [[1.0]]), "B has shape"),
        (([[-1.0]], [[1.0]], [[1.0, 2.0]]), "C has shape"),
        (([[-1.0]], [[1.0]], [[1.0]], [[1.0, 0.0]]), "D has shape"),
        (([[np.nan]], [[1.0]], [[1.0]]), "non-finite"),
        (([[-1.0]], [[np.inf]], [[1.0]]), "non-finite"),
        (([[-1.0 + 1j]], [[1.0]], [[1.0]]), "real"),
        (([-1.0], [[1.0]], [[1.0]]), "2-D"),
        ((np.zeros((1, 1)), np.zeros((1, 0)), [[1.0]]), "at least one input"),
    ],
)
def test_bad_inputs(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        hinf_norm(*args)
    with pytest.raises(ValueError, match=match):
        hinf_norm_sweep(*args)


@pytest.mark.parametrize("rtol", [0.0, -1e-6, 0.5, float("nan")])
def test_bad_rtol(rtol: float) -> None:
    with pytest.raises(ValueError, match="rtol"):
        hinf_norm([[-1.0]], [[1.0]], [[1.0]], rtol=rtol)


@pytest.mark.parametrize("kwargs", [{"n": 1}, {"n": 2.5}, {"omega_min": 10, "omega_max": 1}])
def test_bad_sweep_spec(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        hinf_norm_sweep([[-1.0]], [[1.0]], [[1.0]], **kwargs)


def test_closed_loop_rejects_wrong_gain_shape() -> None:
    with pytest.raises(ValueError, match="K has shape"):
        closed_loop(*published_model(), PAPER_C1, PAPER_D12, PAPER_K.T)
