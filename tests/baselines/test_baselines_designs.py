"""The delay-robust designs of issue 17: lqg and hinf-pole, certified by baselines.loop."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from baselines.controllers import StateSpaceController
from baselines.hinf import SynthesisError
from baselines.hinf_pole import (
    DEFAULT_REGION,
    POLE_BACKOFF,
    POLE_GAMMA,
    HInfPoleController,
    PoleRegion,
    design_gamma,
    synthesize_pole,
)
from baselines.loop import certify_loop
from baselines.lqg import DESIGN_DELAY, LQGController, lqg_design
from experiments.certify.roa import settle
from experiments.run.policies import make_policy
from furuta_gym.config import FurutaConfig


def _radii(ctrl, delays=4):
    return certify_loop(FurutaConfig(), ctrl, delays_listed=delays).spectral_radius_by_delay


def test_lqg_is_stable_from_0_to_40_ms() -> None:
    ctrl = LQGController(dt=0.01)
    cert = certify_loop(FurutaConfig(), ctrl.discrete_realization(), delays_listed=4)
    assert cert.free_disk_mode and cert.stable
    assert max(cert.spectral_radius_by_delay) < 1.0
    assert cert.delay_margin_steps >= 5
    assert DESIGN_DELAY == 2  # documented nominal delay; the env's delay is never read


def test_lqg_holds_at_40_ms_in_the_env() -> None:
    tilt = np.array([[0.0, 0.0, np.radians(1.0), 0.0]])
    labels, _ = settle(
        functools.partial(make_policy, "lqg"), tilt, env_options={"measurement_delay": 4}
    )
    assert labels[0] == "settled"


def test_lqg_design_checks_arguments() -> None:
    with pytest.raises(ValueError, match="delay"):
        lqg_design(0.01, delay=-1)
    with pytest.raises(ValueError, match="w_std"):
        lqg_design(0.01, w_std=0.0)


def test_state_space_controller_runs_its_realization() -> None:
    r = lqg_design(0.01, delay=1)
    ctrl = StateSpaceController(r)
    rng = np.random.default_rng(1)
    obs = 1e-3 * rng.standard_normal((20, 5))
    xi = np.linalg.solve(np.eye(r.order) - r.Ac, r.Bc @ obs[0, :4])  # starts at rest
    for o in obs:
        u, xi = r.torque(xi, o)
        assert ctrl.predict(o)[0][0] == pytest.approx(float(u[0]) / 0.2, rel=1e-5, abs=1e-7)
    with pytest.raises(ValueError, match="Δt"):
        StateSpaceController(r, dt=0.005)


def test_hinf_pole_is_certified_in_its_region() -> None:
    result, region = synthesize_pole(DEFAULT_REGION)
    assert region.contains(result.closed_loop_poles)
    assert result.hinf_norm <= result.gamma * (1 + 1e-6)
    assert result.lmi_max_eig < 0
    # Two phases: γ backed off from the minimized estimate by POLE_BACKOFF.
    assert result.gamma == pytest.approx((1 + POLE_BACKOFF) * result.gamma_min, rel=1e-12)
    # The paper's (16) is unstable at one step; this design at up to 4 (40 ms).
    radii = _radii(HInfPoleController(dt=0.01).discrete_realization())
    assert max(radii) < 1.0


def test_shipped_hinf_pole_solves_once_at_its_fixed_level(monkeypatch) -> None:
    """The shipped design does not carry the minimization's kernel-dependent digits."""
    import baselines.hinf as hinf

    calls = []
    real = hinf._solve

    def solve(prob, solver, options):
        calls.append(prob.objective.args[0].is_constant())  # a feasibility problem
        return real(prob, solver, options)

    monkeypatch.setattr(hinf, "_solve", solve)
    assert design_gamma(DEFAULT_REGION) == POLE_GAMMA
    assert design_gamma(PoleRegion(alpha=1.0)) is None
    result, _ = synthesize_pole(DEFAULT_REGION, gamma=design_gamma(DEFAULT_REGION))
    assert calls == [True]
    assert result.gamma == POLE_GAMMA and result.gamma_min is None
    assert result.status == "optimal" and result.hinf_norm <= POLE_GAMMA
    np.testing.assert_allclose(result.K.ravel(), [0.03995, 0.90738, 0.14302], rtol=1e-4)


def test_infeasible_level_raises() -> None:
    # Below the best state-feedback level (1.14, docs/site/baselines.md) no gain exists,
    # region or not.
    with pytest.raises(SynthesisError) as exc:
        synthesize_pole(DEFAULT_REGION, gamma=1.0)
    assert exc.value.status in {"infeasible", "infeasible_inaccurate"}


def test_region_validation() -> None:
    with pytest.raises(ValueError, match="zeta"):
        PoleRegion(zeta=1.5)
    with pytest.raises(ValueError, match="empty"):
        PoleRegion(alpha=5.0, radius=2.0)
    assert PoleRegion(alpha=1.0).contains(np.array([-1.5 + 3j]))
    assert not PoleRegion(zeta=0.7).contains(np.array([-1.0 + 3j]))


@pytest.fixture(scope="module")
def hinf_delay():
    from baselines.hinf_delay import DEFAULT_DESIGN, synthesize_delay

    return synthesize_delay(DEFAULT_DESIGN)  # Riccati gain + Kalman filter, no solver


def test_hinf_delay_is_certified_over_its_range(hinf_delay) -> None:
    from baselines.hinf_delay import DELAY_GAMMA

    r = hinf_delay
    assert r.status == "riccati" and r.gamma == DELAY_GAMMA
    assert r.gamma_min == pytest.approx(0.75636, abs=1e-5) and r.gamma > 1.4 * r.gamma_min
    assert r.gamma_min < r.hinf_norm <= r.gamma  # the state-feedback loop: < γ, ≥ γ_min
    assert r.feasible_delays == [0, 1, 2, 3, 4]
    assert all(r.vertex_radius[d] < 1.0 and r.vertex_gamma[d] is not None for d in range(5))
    # On the published matrices stable at 0-4 steps (5 is not); in the env's loop (Table 2
    # plant, velocity filter) at 0-5 steps.
    cert = certify_loop(FurutaConfig(), r.controller, delays_listed=4)
    assert cert.free_disk_mode and cert.stable
    assert max(cert.spectral_radius_by_delay) < 1.0
    assert cert.delay_margin_steps >= 5  # issue 23's target: >= 4


def _game_value_iteration(plant, gamma: float, steps: int = 20000) -> np.ndarray:
    """The discrete H∞ state-feedback gain by iterating the game Riccati recursion from
    X = 0 (the finite-horizon game's value), written out independently of riccati_gain."""
    Phi, Gw, Gu, C1, D12 = plant
    X = np.zeros_like(Phi)
    B = np.hstack([Gw, Gu])
    R = np.diag([-(gamma**2)] * Gw.shape[1] + [float((D12.T @ D12)[0, 0])])
    S = np.hstack([np.zeros((3, Gw.shape[1])), C1.T @ D12])
    for _ in range(steps):
        # one step of the game: u minimizes, ω maximizes |z|² − γ²|ω|² + x⁺ᵀ X x⁺
        F = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ Phi + S.T)
        X_new = Phi.T @ X @ Phi + C1.T @ C1 - (Phi.T @ X @ B + S) @ F
        X_new = 0.5 * (X_new + X_new.T)
        if np.max(np.abs(X_new - X)) < 1e-14 * max(1.0, np.max(np.abs(X))):
            X = X_new
            break
        X = X_new
    return -F[Gw.shape[1] :]


def test_hinf_delay_gain_is_unique_and_deterministic(hinf_delay) -> None:
    """The gain does not depend on how it is computed: two calls agree bit for bit, a
    bisection with another tolerance leaves it unchanged, and the game's value iteration (an
    independent algorithm) converges to the same gain."""
    from baselines.hinf_delay import (
        DEFAULT_DESIGN,
        design_plant,
        optimal_level,
        riccati_gain,
        synthesize_delay,
    )

    again = synthesize_delay(DEFAULT_DESIGN)
    assert np.array_equal(again.K, hinf_delay.K)
    for m in ("Ac", "Bc", "Cc", "Dc"):
        assert np.array_equal(getattr(again.controller, m), getattr(hinf_delay.controller, m))
    plant = design_plant(0.01)
    tight = optimal_level(plant, rtol=1e-10)
    assert tight == pytest.approx(hinf_delay.gamma_min, rel=2e-6) and tight <= hinf_delay.gamma_min
    K_iter = _game_value_iteration(plant, hinf_delay.gamma)
    np.testing.assert_allclose(K_iter, hinf_delay.K, rtol=1e-8)
    np.testing.assert_allclose(riccati_gain(plant, hinf_delay.gamma), hinf_delay.K, rtol=0)


def test_riccati_gain_exists_exactly_above_the_optimum_and_tends_to_lqr() -> None:
    from baselines.hinf_delay import DelayDesign, design_plant, optimal_level, riccati_gain
    from baselines.lqg import lqr_discrete

    plant = design_plant(0.01)
    g = optimal_level(plant)
    assert riccati_gain(plant, g * (1 - 1e-4)) is None
    assert riccati_gain(plant, g * (1 + 1e-4)) is not None
    # As γ → ∞ the game is the LQR problem of z: with the paper's weights, lqg's gain.
    paper = design_plant(0.01, DelayDesign(disk_weight=0.1))
    np.testing.assert_allclose(riccati_gain(paper, 1e5), lqr_discrete(0.01)[:, 1:], rtol=1e-6)


def test_hinf_delay_below_the_optimum_names_infeasible() -> None:
    """A failed design raises SynthesisError naming its status; no solver, so on every CPU."""
    from baselines.hinf_delay import DelayDesign, synthesize_delay

    with pytest.raises(SynthesisError, match="infeasible") as exc:
        synthesize_delay(DelayDesign(gamma=0.7))  # γ_min = 0.756
    assert exc.value.status == "infeasible" and exc.value.gamma_estimate == 0.7


def test_hinf_delay_names_the_delays_it_cannot_certify() -> None:
    from baselines.hinf_delay import DELAY_GAMMA, DelayDesign, synthesize_delay

    with pytest.raises(SynthesisError, match=r"not stable at delays \[5, 6, 7\]") as exc:
        synthesize_delay(DelayDesign(gamma=DELAY_GAMMA, delays=(0, 7)))
    assert exc.value.status == "delay_range_infeasible"


def test_hinf_delay_backs_off_from_its_own_optimum() -> None:
    from baselines.hinf_delay import DelayDesign, synthesize_delay

    r = synthesize_delay(DelayDesign(rho=2.0, backoff=0.5))
    assert r.gamma == pytest.approx(1.5 * r.gamma_min, rel=1e-12)
    assert r.hinf_norm <= r.gamma and r.feasible_delays[:5] == [0, 1, 2, 3, 4]


def test_a_solver_exception_is_a_synthesis_error_naming_solver_error(monkeypatch) -> None:
    """Clarabel raising (as it does under OpenBLAS's SkylakeX kernel on a marginal
    instance) becomes SynthesisError("solver_error"), not a traceback."""
    import cvxpy as cp

    from baselines.hinf import _solve

    prob = cp.Problem(cp.Minimize(cp.Variable()), [])

    def fail(*args, **kwargs):
        raise cp.error.SolverError("Solver 'CLARABEL' failed.")

    monkeypatch.setattr(prob, "solve", fail)
    with pytest.raises(SynthesisError) as exc:
        _solve(prob, "CLARABEL", None)
    assert exc.value.status == "solver_error"


def test_delay_design_validation() -> None:
    from baselines.hinf_delay import DelayDesign

    with pytest.raises(ValueError, match="low <= high"):
        DelayDesign(delays=(3, 1))
    with pytest.raises(ValueError, match="noise_std"):
        DelayDesign(noise_std=0.0)
    with pytest.raises(ValueError, match="disk_weight"):
        DelayDesign(disk_weight=0.0)
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="gamma"):
            DelayDesign(gamma=bad)
