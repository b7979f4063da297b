"""The linear loop of baselines.loop against the env, closed forms and the issue's figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines.controllers import HInfObserverController, HInfStateFeedback, LQRController
from baselines.loop import DiscreteController, build_loop, certify_loop
from baselines.norms import hinf_norm_discrete
from furuta_gym.config import FurutaConfig
from furuta_gym.envs import FurutaEnv
from furuta_gym.linear import published_model


def test_discrete_norm_first_order() -> None:
    # G(z) = 1/(z − p): peak 1/(1 − p) at z = 1 for 0 < p < 1, 1/(1 + p) at z = −1 for p < 0.
    assert hinf_norm_discrete([[0.9]], [[1.0]], [[1.0]]) == pytest.approx(10.0, rel=1e-5)
    assert hinf_norm_discrete([[-0.5]], [[1.0]], [[1.0]]) == pytest.approx(2.0, rel=1e-5)
    assert hinf_norm_discrete([[1.01]], [[1.0]], [[1.0]]) == math.inf


def test_discrete_norm_against_sweep() -> None:
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    B, C, D = rng.standard_normal((5, 2)), rng.standard_normal((3, 5)), rng.standard_normal((3, 2))
    z = np.exp(1j * np.linspace(0, math.pi, 20001))
    G = C @ np.linalg.solve(z[:, None, None] * np.eye(5) - A, B) + D
    sweep = float(np.max(np.linalg.svd(G, compute_uv=False)[:, 0]))
    norm = hinf_norm_discrete(A, B, C, D)
    assert sweep <= norm * (1 + 1e-6)
    assert norm == pytest.approx(sweep, rel=1e-3)


@pytest.mark.parametrize(
    ("cls", "delay"), [(HInfObserverController, 0), (HInfObserverController, 2), (LQRController, 1)]
)
def test_loop_reproduces_the_env(cls: type, delay: int) -> None:
    # From a tiny tilt, without quantization, the env's torques are the linear loop's.
    options = {"encoder_counts": 0, "measurement_delay": delay}
    env = FurutaEnv(**options)
    ctrl = cls.for_env(env)
    x0 = np.array([0.0, 0.0, 1e-4, -2e-4])
    obs, _ = env.reset(seed=0, options={"state": x0})
    loop = build_loop(FurutaConfig(**options), ctrl.discrete_realization())
    Acl = loop.closed[0]
    X = np.zeros(Acl.shape[0])
    X[:4] = x0
    y0 = x0[[0, 2]]
    labels = loop.labels
    for j in range(1, delay + 1):
        X[labels.index(f"y1[k-{j}]")] = y0[0]
        X[labels.index(f"y2[k-{j}]")] = y0[1]
    X[labels.index("m1[k-1]")], X[labels.index("m2[k-1]")] = y0
    if ctrl.discrete_realization().order:
        X[labels.index("ξ0") :] = -(ctrl.b / ctrl.a) * y0  # (16) starts at rest
    got, want = [], []
    for _ in range(150):
        action, _ = ctrl.predict(obs)
        obs, _, terminated, _, info = env.step(action)
        assert not terminated
        got.append(info["torque"])
        want.append(float((loop.Cu @ X)[0]))
        X = Acl @ X
    got, want = np.array(got), np.array(want)
    assert np.max(np.abs(got - want)) <= 2e-3 * np.max(np.abs(want))


def _cert(cls: type, delay: int = 0, **options: object):
    config = FurutaConfig(measurement_delay=delay, **options)
    return certify_loop(config, cls(dt=config.dt).discrete_realization())


def test_hinf_16_unstable_at_one_step() -> None:
    assert _cert(HInfObserverController).stable
    cert = _cert(HInfObserverController, delay=1)
    assert not cert.stable and cert.spectral_radius > 1.0
    assert _cert(HInfObserverController).delay_margin_steps == 1


def test_issue_figures_on_the_fitted_plant() -> None:
    # The issue's independent analysis: 0.988 / 1.054 (lqr, 1 / 2 steps), 1.126 (paper's K,
    # 1 step). Its figures are those of the plant fitted to the published matrices
    # (params="paper_fit"); on Table 2 as printed (the env's default) they are
    # 0.979 / 1.044 / 1.111, with the same verdicts.
    lqr = _cert(LQRController, params="paper_fit").spectral_radius_by_delay
    ideal = _cert(HInfStateFeedback, params="paper_fit").spectral_radius_by_delay
    assert lqr[1] == pytest.approx(0.988, abs=2e-3)
    assert lqr[2] == pytest.approx(1.054, abs=2e-3)
    assert ideal[1] == pytest.approx(1.126, abs=2e-3)
    table2 = _cert(LQRController).spectral_radius_by_delay
    assert table2[1] < 1.0 < table2[2]


def test_paper_norm_in_the_fast_limit() -> None:
    # The paper's K (15) observing the true state, published model: ‖T_zω‖∞ = 2.90.
    config = FurutaConfig(control_hz=1000.0, privileged=True)
    cert = certify_loop(
        config, HInfStateFeedback(dt=config.dt).discrete_realization(), model=published_model()
    )
    assert cert.stable
    assert cert.hinf_norm == pytest.approx(2.90, rel=0.01)


@pytest.mark.parametrize("cls", [HInfObserverController, HInfStateFeedback, LQRController])
def test_margins_are_consistent(cls: type) -> None:
    config = FurutaConfig()
    ctrl = cls(dt=config.dt).discrete_realization()
    cert = certify_loop(config, ctrl)
    assert cert.free_disk_mode and cert.stable
    # The whole-step margin is the first step beyond the frequency-response margin.
    assert cert.delay_margin_steps == math.ceil(cert.delay_margin_s / config.dt)
    # The disk margin guarantees a gain-only range inside the true gain margins.
    alpha = cert.disk_margin
    disk_db = 20 * math.log10((2 + alpha) / (2 - alpha))
    assert 0 < disk_db <= cert.gain_margin_up_db and disk_db <= cert.gain_margin_down_db
    assert math.degrees(2 * math.atan(alpha / 2)) <= abs(cert.phase_margin_deg) + 1e-9
    # The upward gain margin is where a scaled controller stops stabilizing.
    k = 10 ** (cert.gain_margin_up_db / 20)
    for factor, stable in ((0.99, True), (1.01, False)):
        scaled = DiscreteController(
            ctrl.Ac, ctrl.Bc, factor * k * ctrl.Cc, factor * k * ctrl.Dc, ctrl.dt
        )
        assert certify_loop(config, scaled).stable is stable


def test_controller_period_must_match() -> None:
    with pytest.raises(ValueError, match="Δt"):
        build_loop(FurutaConfig(control_hz=200.0), LQRController(dt=0.01).discrete_realization())
