"""The delay-robust designs of issue 17: lqg and hinf-pole, certified by baselines.loop."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from baselines.controllers import StateSpaceController
from baselines.hinf import SynthesisError
from baselines.hinf_pole import DEFAULT_REGION, HInfPoleController, PoleRegion, synthesize_pole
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
    # The paper's (16) is unstable at one step; this design at up to 4 (40 ms).
    radii = _radii(HInfPoleController(dt=0.01).discrete_realization())
    assert max(radii) < 1.0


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

    return synthesize_delay(DEFAULT_DESIGN)  # about a minute: one output-feedback SDP


def test_hinf_delay_is_certified_over_its_range(hinf_delay) -> None:
    r = hinf_delay
    assert r.status == "optimal" and r.lmi_max_eig > 0
    assert r.hinf_norm <= r.gamma
    assert r.feasible_delays == [0, 1, 2]  # the design plant's vertices
    # In the env's loop (Table 2 plant, velocity filter): stable from 0 to 40 ms.
    cert = certify_loop(FurutaConfig(), r.controller, delays_listed=4)
    assert cert.free_disk_mode and cert.stable
    assert max(cert.spectral_radius_by_delay) < 1.0
    assert cert.delay_margin_steps >= 5


@pytest.mark.parametrize("failing_phase", [1, 2])
def test_hinf_delay_failure_names_the_status(monkeypatch, failing_phase) -> None:
    """A solve that does not end optimal raises, naming the status: no silent fallback.

    (The failure is forced: whether Clarabel reaches ``optimal`` on a marginal instance
    depends on the CPU, so a real marginal instance would not fail everywhere.)
    """
    import baselines.hinf_delay as hd

    calls = []

    def solve(prob, solver, options):
        calls.append(solver)
        if len(calls) == failing_phase:
            return "infeasible", 0.0
        return real(prob, solver, options)

    real = hd._solve
    monkeypatch.setattr(hd, "_solve", solve)
    with pytest.raises(SynthesisError, match="infeasible") as exc:
        hd.synthesize_delay(hd.DelayDesign(nominal=1, delays=(1, 1)))
    assert exc.value.status == "infeasible" and len(calls) == failing_phase


def test_delay_design_validation() -> None:
    from baselines.hinf_delay import DelayDesign

    with pytest.raises(ValueError, match="low <= high"):
        DelayDesign(delays=(3, 1))
    with pytest.raises(ValueError, match="noise_std"):
        DelayDesign(noise_std=0.0)
