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
from experiments.policies import make_policy
from experiments.roa import settle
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
    # Below the best state-feedback level (1.14, README) no gain exists, region or not.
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

    return synthesize_delay(DEFAULT_DESIGN)  # one output-feedback SDP at the fixed level


def test_hinf_delay_is_certified_over_its_range(hinf_delay) -> None:
    from baselines.hinf_delay import DELAY_GAMMA

    r = hinf_delay
    assert r.status == "optimal" and r.lmi_max_eig > 0
    assert r.gamma == DELAY_GAMMA and r.gamma_min is None and r.phase1_status is None
    assert r.hinf_norm <= r.gamma
    assert r.feasible_delays == [0, 1, 2]  # the design plant's vertices
    assert all(r.vertex_radius[d] < 1.0 and r.vertex_gamma[d] is not None for d in (0, 1, 2))
    assert r.vertex_gamma[2] == pytest.approx(r.hinf_norm, rel=1e-9)  # the nominal delay
    # In the env's loop (Table 2 plant, velocity filter): stable from 0 to 40 ms.
    cert = certify_loop(FurutaConfig(), r.controller, delays_listed=4)
    assert cert.free_disk_mode and cert.stable
    assert max(cert.spectral_radius_by_delay) < 1.0
    assert cert.delay_margin_steps >= 5


def _mocked_solves(monkeypatch, statuses):
    """Replace hinf_delay's solver call: the i-th solve ends with ``statuses[i]``, and a
    minimization (γ a variable) gets γ = 5.6, without solving anything."""
    import baselines.hinf_delay as hd

    calls = []

    def solve(prob, solver, options):
        calls.append(solver)
        for v in prob.variables():
            v.value = 5.6 if v.shape == () else np.zeros(v.shape)
        return statuses[len(calls) - 1], 0.0

    monkeypatch.setattr(hd, "_solve", solve)
    return calls


@pytest.mark.parametrize("status", ["infeasible", "optimal_inaccurate", "solver_error"])
def test_hinf_delay_at_a_fixed_level_names_the_failed_status(monkeypatch, status) -> None:
    """A solve that does not end optimal raises, naming the status: no silent fallback.

    (The failure is forced, so it happens on every CPU: whether Clarabel reaches
    ``optimal`` on a marginal instance depends on the BLAS kernel.)
    """
    import baselines.hinf_delay as hd

    calls = _mocked_solves(monkeypatch, [status])
    with pytest.raises(SynthesisError, match=status) as exc:
        hd.synthesize_delay(hd.DelayDesign(nominal=1, delays=(1, 1), gamma=7.0))
    assert exc.value.status == status and exc.value.gamma_estimate == 7.0
    assert len(calls) == 1  # one solve at the fixed level, no minimization


@pytest.mark.parametrize("phase1", ["optimal", "optimal_inaccurate"])
def test_hinf_delay_backs_off_from_the_minimized_level(monkeypatch, phase1) -> None:
    import baselines.hinf_delay as hd

    calls = _mocked_solves(monkeypatch, [phase1, "infeasible"])
    with pytest.raises(SynthesisError, match="infeasible") as exc:
        hd.synthesize_delay(hd.DelayDesign(nominal=1, delays=(1, 1), backoff=0.3))
    assert exc.value.gamma_estimate == pytest.approx(1.3 * 5.6, rel=1e-12)
    assert len(calls) == 2


@pytest.mark.parametrize("phase1", ["infeasible", "solver_error", "unbounded"])
def test_hinf_delay_minimization_failure_names_the_status(monkeypatch, phase1) -> None:
    import baselines.hinf_delay as hd

    calls = _mocked_solves(monkeypatch, [phase1])
    with pytest.raises(SynthesisError, match=phase1) as exc:
        hd.synthesize_delay(hd.DelayDesign(nominal=1, delays=(1, 1)))
    assert exc.value.status == phase1 and len(calls) == 1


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


def test_hinf_delay_checks_its_recovered_controller(monkeypatch) -> None:
    """An ``optimal`` status alone is not accepted: the rebuilt LMI is checked (here the
    mocked solution X = Y = 0 ... is not a solution)."""
    import baselines.hinf_delay as hd

    _mocked_solves(monkeypatch, ["optimal"])
    with pytest.raises(SynthesisError) as exc:
        hd.synthesize_delay(hd.DelayDesign(nominal=1, delays=(1, 1), gamma=7.0))
    assert exc.value.status == "lmi_not_negative"


def test_delay_design_validation() -> None:
    from baselines.hinf_delay import DelayDesign

    with pytest.raises(ValueError, match="low <= high"):
        DelayDesign(delays=(3, 1))
    with pytest.raises(ValueError, match="noise_std"):
        DelayDesign(noise_std=0.0)
    for bad in (0.0, -1.0, float("nan"), True):
        with pytest.raises(ValueError, match="gamma"):
            DelayDesign(gamma=bad)
