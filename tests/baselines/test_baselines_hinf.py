"""H∞ synthesis: Theorem 1 (LMI (13)), the bounded-real lemma and their certificates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from baselines.hinf import (
    CertificateError,
    SynthesisError,
    SynthesisResult,
    certify,
    gain_level,
    optimal_state_feedback_gamma,
    riccati_state_feedback,
    synthesize,
    synthesize_brl,
)
from baselines.norms import closed_loop, hinf_norm, hinf_norm_sweep
from baselines.paper import PAPER_C1, PAPER_D12, PAPER_GAMMA, PAPER_K
from furuta_gym.linear import published_model, reduced_model
from furuta_gym.params import FurutaParams

PLANTS = {
    "published": published_model,
    "table2": lambda: reduced_model(FurutaParams.table2()),
    "paper_fit": lambda: reduced_model(FurutaParams.paper_fit()),
}


def plant(name: str) -> tuple[np.ndarray, ...]:
    A, B1, B2 = PLANTS[name]()
    return A, B1, B2, PAPER_C1, PAPER_D12


@pytest.fixture(scope="module")
def thm1() -> dict[str, SynthesisResult]:
    return {name: synthesize(*plant(name)) for name in PLANTS}


@pytest.fixture(scope="module")
def gamma_opt() -> dict[str, float]:
    return {name: optimal_state_feedback_gamma(*plant(name)) for name in PLANTS}


def printed_lmi13(A, B1, B2, C1, Y, V, N, gamma) -> np.ndarray:
    """LMI (13) exactly as printed (6×6 blocks), both triangles, written out independently."""
    n, q = B1.shape
    p, m = C1.shape[0], B2.shape[1]
    L = [
        [-(V.T + V)],
        [A @ V + Y + B2 @ N, -Y],
        [np.zeros((q, n)), B1.T, -gamma * np.eye(q)],
        [C1 @ V, np.zeros((p, n)), np.zeros((p, q)), -gamma * np.eye(p)],
        [N, np.zeros((m, n)), np.zeros((m, q)), np.zeros((m, p)), -gamma * np.eye(m)],
        [V, np.zeros((n, n)), np.zeros((n, q)), np.zeros((n, p)), np.zeros((n, m)), -Y],
    ]
    rows = [[L[i][j] if j <= i else L[j][i].T for j in range(6)] for i in range(6)]
    return np.block(rows)


# ------------------------------------------------------------------------- Theorem 1
@pytest.mark.parametrize("name", list(PLANTS))
def test_minimized_gamma_beats_published_and_certifies(thm1, name: str) -> None:
    r = thm1[name]
    A, B1, B2, C1, D12 = plant(name)
    print(
        f"\n{name}: theorem1 γ = {r.gamma:.5f}, K = {np.array2string(r.K, precision=5)}, "
        f"‖T‖∞ = {r.hinf_norm:.5f}, poles = {np.round(r.closed_loop_poles, 3)}, "
        f"cond V = {r.cond_V:.1f}, {r.solve_time * 1e3:.0f} ms"
    )
    assert r.lmi == "theorem1" and r.status == "optimal" and r.solver == "CLARABEL"
    assert 0 < r.gamma <= PAPER_GAMMA
    assert r.K.shape == (1, 3)
    # Independent re-check of everything the certificate claims.
    np.testing.assert_allclose(r.K, r.N @ np.linalg.inv(r.V), rtol=1e-9)
    assert np.max(np.linalg.eigvals(A + B2 @ r.K).real) < 0
    cl = closed_loop(A, B1, B2, C1, D12, r.K)
    assert hinf_norm(*cl) <= r.gamma
    assert hinf_norm_sweep(*cl) <= r.gamma
    assert r.hinf_norm == pytest.approx(hinf_norm(*cl), rel=1e-5)
    assert r.lmi_max_eig <= -0.5 * r.margin
    M = printed_lmi13(A, B1, B2, C1, r.Y, r.V, r.N, r.gamma)
    assert np.max(np.linalg.eigvalsh(M)) < 0


def test_theorem1_solution_solves_the_brl_with_the_same_y(thm1) -> None:
    # Appendix 9.2 via the projection lemma: (13) ⇒ BRL(Y, N = K Y, γ) and Y > B1 B1ᵀ / γ.
    # The second condition is where (13) is conservative: it is active at the optimum.
    r = thm1["published"]
    A, B1, B2, C1, D12 = plant("published")
    T = (A + B2 @ r.K) @ r.Y
    CY = (C1 + D12 @ r.K) @ r.Y
    brl = np.block(
        [
            [T + T.T, B1, CY.T],
            [B1.T, -r.gamma * np.eye(2), np.zeros((2, 4))],
            [CY, np.zeros((4, 2)), -r.gamma * np.eye(4)],
        ]
    )
    assert np.max(np.linalg.eigvalsh(brl)) < 0
    extra = np.linalg.eigvalsh(r.Y - B1 @ B1.T / r.gamma)
    assert extra.min() > 0
    assert extra.min() < 1e-6 * extra.max()


def test_minimized_gamma_value_on_published_model(thm1) -> None:
    # Regression figure (the paper reports 4.9139 from the Matlab LMI toolbox).
    assert thm1["published"].gamma == pytest.approx(4.1608, rel=1e-3)


def test_feasible_at_published_gamma() -> None:
    r = synthesize(*plant("published"), gamma=PAPER_GAMMA)
    print(f"\nfeasibility at γ = {PAPER_GAMMA}: K = {r.K}, ‖T‖∞ = {r.hinf_norm:.5f}")
    assert r.gamma == PAPER_GAMMA and r.gamma_min is None
    assert r.hinf_norm <= PAPER_GAMMA
    assert np.all(r.closed_loop_poles.real < 0)


def test_printed_and_general_variants_agree(thm1) -> None:
    r = synthesize(*plant("published"), variant="printed")
    assert r.variant == "printed"
    assert r.gamma == pytest.approx(thm1["published"].gamma, rel=1e-5)


def test_backoff_gives_a_feasible_point_above_the_minimum(thm1) -> None:
    r = synthesize(*plant("published"), backoff=0.05)
    assert r.gamma_min == pytest.approx(thm1["published"].gamma, rel=1e-5)
    assert r.gamma == pytest.approx(1.05 * r.gamma_min)
    assert r.phase1_status == "optimal" and r.hinf_norm <= r.gamma


def test_paper_gain_is_certified_by_theorem1_at_published_gamma() -> None:
    level = gain_level(*plant("published"), PAPER_K, lmi="theorem1")
    print(f"\nsmallest γ that (13) proves for the paper's K: {level:.5f}")
    assert level <= PAPER_GAMMA
    cert = certify(*plant("published"), PAPER_K, PAPER_GAMMA)
    assert level >= cert.hinf_norm


def test_general_d12_with_cross_term() -> None:
    # D12ᵀ C1 ≠ 0: only the general variant applies, and the certificate still holds.
    A, B1, B2, _, _ = plant("published")
    C1 = np.array([[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1], [0.05, 0.02, 0]])
    D12 = np.array([[0.0], [0.0], [0.0], [2.0]])
    r = synthesize(A, B1, B2, C1, D12)
    assert r.hinf_norm <= r.gamma
    assert hinf_norm(*closed_loop(A, B1, B2, C1, D12, r.K)) <= r.gamma
    with pytest.raises(ValueError, match="printed"):
        synthesize(A, B1, B2, C1, D12, variant="printed")


@pytest.mark.parametrize("seed", range(3))
def test_random_plants_certify(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n, q, m = 4, 2, 2
    A = rng.normal(size=(n, n))
    B1, B2 = rng.normal(size=(n, q)), rng.normal(size=(n, m))
    C1 = np.vstack([np.eye(n), np.zeros((m, n))])
    D12 = np.vstack([np.zeros((n, m)), np.eye(m)])
    r = synthesize(A, B1, B2, C1, D12)
    b = synthesize_brl(A, B1, B2, C1, D12, gamma=r.gamma)
    assert hinf_norm(*closed_loop(A, B1, B2, C1, D12, r.K)) <= r.gamma
    assert b.hinf_norm <= r.gamma
    assert optimal_state_feedback_gamma(A, B1, B2, C1, D12) <= r.gamma


# ------------------------------------------------------------------------------ BRL
@pytest.mark.parametrize("name", list(PLANTS))
def test_brl_is_less_conservative_than_theorem1(thm1, gamma_opt, name: str) -> None:
    # Theorem 1 ⇒ BRL (appendix 9.2), and the BRL is exact: γ_opt ≤ γ_thm1.
    g_opt, r1 = gamma_opt[name], thm1[name]
    assert g_opt < r1.gamma
    b = synthesize_brl(*plant(name), gamma=r1.gamma)
    assert b.lmi == "brl" and b.V is None and b.cond_V is None
    assert b.hinf_norm <= r1.gamma


@pytest.mark.parametrize("name", list(PLANTS))
def test_brl_is_exact_around_the_riccati_optimum(gamma_opt, name: str) -> None:
    g_opt = gamma_opt[name]
    b = synthesize_brl(*plant(name), backoff=0.02)
    print(
        f"\n{name}: γ_opt (Riccati) = {g_opt:.5f}, BRL γ_min ≈ {b.gamma_min:.5f} "
        f"({b.phase1_status}), backed-off γ = {b.gamma:.5f}, K = "
        f"{np.array2string(b.K, precision=4)}, ‖T‖∞ = {b.hinf_norm:.5f}, "
        f"{b.solve_time * 1e3:.0f} ms"
    )
    assert b.gamma >= g_opt * (1 - 1e-6)
    assert b.gamma_min == pytest.approx(g_opt, rel=1e-5)  # the Riccati infimum itself
    assert b.phase1_status == "riccati_bisection" and b.status == "riccati"
    assert b.gamma == pytest.approx(1.02 * b.gamma_min)
    assert g_opt * (1 - 1e-6) <= b.hinf_norm <= b.gamma
    # Y = γ X⁻¹, N = K Y: the BRL holds with equality for the central gain
    assert abs(b.lmi_max_eig) < 1e-8 and np.allclose(b.N, b.K @ b.Y)
    with pytest.raises(SynthesisError) as info:
        synthesize_brl(*plant(name), gamma=0.95 * g_opt)
    assert info.value.status == "infeasible"


def test_brl_backed_off_gain_is_the_unique_riccati_gain() -> None:
    """The default ``design --lmi brl`` gain does not depend on a solver: two calls agree bit
    for bit and scipy's Riccati solver (another algorithm: indefinite R = diag(−γ², 1))
    gives the same gain."""
    from scipy.linalg import solve_continuous_are

    A, B1, B2, C1, D12 = plant("published")
    b = synthesize_brl(A, B1, B2, C1, D12, backoff=0.02)
    assert np.array_equal(synthesize_brl(A, B1, B2, C1, D12, backoff=0.02).K, b.K)
    q = B1.shape[1]
    R = np.diag([-(b.gamma**2)] * q + [1.0])
    S = np.hstack([np.zeros((3, q)), C1.T @ D12])
    X = solve_continuous_are(A, np.hstack([B1, B2]), C1.T @ C1, R, s=S)
    np.testing.assert_allclose(-(B2.T @ X + S[:, q:].T), b.K, rtol=1e-7)
    with pytest.raises(SynthesisError) as info:  # below the optimum: no Riccati solution
        riccati_state_feedback(A, B1, B2, C1, D12, 0.99 * b.gamma_min)
    assert info.value.status == "infeasible"


def test_brl_analysis_level_equals_the_norm() -> None:
    level = gain_level(*plant("published"), PAPER_K, lmi="brl")
    assert level == pytest.approx(certify(*plant("published"), PAPER_K).hinf_norm, rel=1e-4)


# ---------------------------------------------------------------------- certificates
def test_certify_paper_gain() -> None:
    cert = certify(*plant("published"), PAPER_K, PAPER_GAMMA)
    np.testing.assert_allclose(cert.closed_loop_poles.real, [-97.46, -5.95, -2.79], atol=0.01)
    assert cert.spectral_abscissa == pytest.approx(-2.795, abs=1e-3)
    assert cert.hinf_norm <= PAPER_GAMMA and cert.gamma == PAPER_GAMMA


def test_certify_rejects_destabilizing_gain() -> None:
    with pytest.raises(CertificateError) as info:
        certify(*plant("published"), np.zeros((1, 3)), PAPER_GAMMA)
    assert info.value.status == "not_stabilizing"
    assert isinstance(info.value, SynthesisError)


def test_certify_rejects_gamma_below_the_norm() -> None:
    with pytest.raises(CertificateError, match="exceeds") as info:
        certify(*plant("published"), PAPER_K, 2.5)
    assert info.value.status == "gamma_exceeded"


# ---------------------------------------------------------------- failures and inputs
@pytest.mark.parametrize("fn", [synthesize, synthesize_brl])
def test_infeasible_gamma_raises_with_status(fn) -> None:
    with pytest.raises(SynthesisError, match="infeasible") as info:
        fn(*plant("published"), gamma=1e-3)
    assert info.value.status == "infeasible"
    assert isinstance(info.value, RuntimeError)


def test_solver_iteration_limit_raises() -> None:
    with pytest.raises(SynthesisError) as info:
        synthesize(*plant("published"), solver_options={"max_iter": 2})
    assert info.value.status not in ("optimal", "infeasible")
    assert info.value.status in str(info.value)


def test_result_is_frozen(thm1) -> None:
    r = thm1["published"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.gamma = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        r.K[0, 0] = 0.0


def _bad(**changes):
    A, B1, B2, C1, D12 = plant("published")
    args = {"A": A, "B1": B1, "B2": B2, "C1": C1, "D12": D12}
    kwargs = {k: changes.pop(k) for k in list(changes) if k not in args}
    args.update(changes)
    return args, kwargs


@pytest.mark.parametrize("fn", [synthesize, synthesize_brl])
@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"A": np.zeros((3, 2))}, "square"),
        ({"B1": np.zeros((2, 2))}, "B1 has shape"),
        ({"B2": np.zeros((3,))}, "2-D"),
        ({"C1": np.zeros((4, 2))}, "C1 has shape"),
        ({"D12": np.zeros((4, 2))}, "D12 has shape"),
        ({"A": np.full((3, 3), np.nan)}, "non-finite"),
        ({"B2": np.array([[318.7], [np.inf], [0.0]])}, "non-finite"),
        ({"gamma": -1.0}, "gamma"),
        ({"gamma": 0.0}, "gamma"),
        ({"gamma": float("nan")}, "gamma"),
        ({"margin": 0.0}, "margin"),
        ({"solver": "NOPE"}, "unknown"),
        ({"solver": "OSQP"}, "SDP"),
        ({"gamma": 5.0, "backoff": 0.1}, "backoff"),
    ],
)
def test_bad_inputs(fn, changes: dict, match: str) -> None:
    args, kwargs = _bad(**changes)
    with pytest.raises(ValueError, match=match):
        fn(**args, **kwargs)


def test_bad_variant() -> None:
    with pytest.raises(ValueError, match="variant"):
        synthesize(*plant("published"), variant="nope")


def test_certify_bad_inputs() -> None:
    with pytest.raises(ValueError, match="gamma"):
        certify(*plant("published"), PAPER_K, -1.0)
    with pytest.raises(ValueError, match="K has shape"):
        certify(*plant("published"), PAPER_K.ravel()[None, :2])


def test_riccati_optimum_rejects_singular_d12() -> None:
    A, B1, B2, C1, _ = plant("published")
    with pytest.raises(ValueError, match="full column rank"):
        optimal_state_feedback_gamma(A, B1, B2, C1, np.zeros((4, 1)))


def test_gain_level_rejects_destabilizing_gain_and_bad_lmi_name() -> None:
    for lmi in ("brl", "theorem1"):
        with pytest.raises(SynthesisError) as info:
            gain_level(*plant("published"), np.zeros((1, 3)), lmi=lmi)
        assert info.value.status == "not_stabilizing"
    with pytest.raises(ValueError, match="lmi"):
        gain_level(*plant("published"), PAPER_K, lmi="nope")
