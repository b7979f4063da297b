import itertools
import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.linalg import expm

import furuta_gym  # noqa: F401
from baselines.controllers import (
    HInfObserverController,
    HInfStateFeedback,
    LQRController,
    ZeroController,
)
from baselines.lqr import lqr_gain
from baselines.observer import DisturbanceObserver
from baselines.paper import PAPER_K
from furuta_gym.linear import PUBLISHED_A, PUBLISHED_B2


def run_episode(controller_cls, env_id="FurutaNav-v0", seed=0, steps=2000, observer=False, **kw):
    env = gym.make(env_id, **kw)
    ctl = controller_cls.for_env(env)
    dob = DisturbanceObserver.for_env(env) if observer else None
    obs, info = env.reset(seed=seed)
    ctl.reset()
    if dob:
        dob.update(obs, 0.0)
    rows = []
    for _ in range(steps):
        action, _ = ctl.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        est = dob.update(obs, info["torque"]) if dob else (0.0, 0.0, 0.0)
        rows.append([info["time"], *info["state"], info["w"], info["command"], *est])
        if terminated or truncated:
            break
    return np.array(rows), terminated


def test_paper_controller_shows_the_papers_magnitudes_on_the_pulse_train():
    # Figs. 8-9: pendulum displacement under 1°, load-disk displacement over 25°.
    trace, fell = run_episode(HInfObserverController, commands="pulses", init_tilt=0.005)
    assert not fell and len(trace) == 2000
    theta1, theta2 = np.degrees(trace[:, 1]), np.degrees(trace[:, 3])
    assert np.max(np.abs(theta2)) < 1.0
    assert np.ptp(theta1) > 25.0
    # Each 2-s press moves the disk over 25° in the pressed direction (fig. 11).
    command = trace[:, 6]
    edges = np.flatnonzero(np.diff(command) != 0) + 1
    for start, stop in itertools.pairwise(edges):
        if command[start] != 0:
            moved = theta1[min(stop + 100, len(theta1) - 1)] - theta1[start]
            assert np.sign(moved) == command[start] and abs(moved) > 25.0


def test_disturbance_observer_recovers_the_perturbation():
    # Section 5.3: ŵ1 ≈ ŵ3, both track w, and ŵ ≈ 0.
    trace, fell = run_episode(
        HInfObserverController, commands="pulses", init_tilt=0.005, observer=True
    )
    assert not fell
    w, w1, w_rate, w3 = trace[:, 5], trace[:, 7], trace[:, 8], trace[:, 9]
    assert np.corrcoef(w, w1)[0, 1] >= 0.9
    assert np.corrcoef(w, w3)[0, 1] >= 0.9
    assert np.corrcoef(w1, w3)[0, 1] >= 0.9
    assert np.sqrt(np.mean(w1**2)) == pytest.approx(np.sqrt(np.mean(w**2)), rel=0.25)
    # A kinematic perturbation would show ŵ ≈ dw/dt; the magnets' torque shows ≈ 0.
    dw = np.diff(w) / 0.01
    assert np.sqrt(np.mean(w_rate**2)) < 0.1 * np.sqrt(np.mean(dw**2))


@pytest.mark.parametrize("cls", [HInfObserverController, HInfStateFeedback, LQRController])
@pytest.mark.parametrize("commands", ["operator", "telegraph"])
def test_classical_controllers_hold_the_pendulum(cls, commands):
    trace, fell = run_episode(cls, commands=commands, steps=1500, seed=3)
    assert not fell
    assert np.max(np.abs(np.degrees(trace[100:, 3]))) < 1.0


def test_zero_controller_lets_it_fall():
    trace, fell = run_episode(ZeroController, env_id="FurutaHold-v0", seed=0)
    assert fell and len(trace) < 300
    action, state = ZeroController().predict(np.ones(5))
    assert action.tolist() == [0.0] and state is None


def test_compensator_is_the_exact_zero_order_hold_discretization():
    dt = 0.01
    ctl = HInfObserverController(dt=dt, torque_limit=1e6)
    # Continuous compensator ṗ = -10 p + 5 θ with θ held: exact step from the matrix exponential.
    M = expm(np.array([[-10.0, 5.0], [0.0, 0.0]]) * dt)
    rng = np.random.default_rng(0)
    thetas = rng.normal(scale=0.01, size=(20, 2))
    p = 0.5 * thetas[0].copy()
    for theta in thetas:
        obs = np.array([theta[0], theta[1], 0.0, 0.0, 0.0])
        action, _ = ctl.predict(obs)
        p_dot = -10 * p + 5 * theta
        u = 0.3 * (PAPER_K[0, 0] * p_dot[0] + PAPER_K[0, 1] * theta[1] + PAPER_K[0, 2] * p_dot[1])
        assert action[0] == pytest.approx(u / 1e6, rel=1e-5)
        p = np.array([M[0, 0] * p[i] + M[0, 1] * theta[i] for i in range(2)])


def test_compensator_starts_at_rest_and_approximates_half_the_velocity():
    ctl = HInfObserverController(dt=0.001, torque_limit=1e6, scale=1.0, K=[1.0, 0.0, 0.0])
    first, _ = ctl.predict(np.array([0.3, 0.0, 0.0, 0.0, 0.0]))
    assert first[0] == 0.0  # ṗ = 0 on the first observation
    for k in range(1, 3000):  # θ1 ramps at 1 rad/s, slowly compared with 10 rad/s
        action, _ = ctl.predict(np.array([0.3 + 0.001 * k, 0.0, 0.0, 0.0, 0.0]))
    assert action[0] * 1e6 == pytest.approx(0.5, rel=1e-2)  # (zero-order hold: +dt/2 lag)


def test_batched_predict_matches_rows_and_episode_start_resets_rows():
    rng = np.random.default_rng(1)
    obs = rng.normal(scale=0.02, size=(30, 3, 5))
    batch = HInfObserverController()
    rows = [HInfObserverController() for _ in range(3)]
    for t in range(30):
        start = np.array([t == 0, t == 10, False])
        a, _ = batch.predict(obs[t], episode_start=start)
        for i in range(3):
            if start[i]:
                rows[i].reset()
            expected, _ = rows[i].predict(obs[t, i])
            np.testing.assert_array_equal(a[i], expected)
    assert a.shape == (3, 1) and a.dtype == np.float32


def test_actions_are_normalized_and_clipped():
    ctl = HInfStateFeedback(torque_limit=0.2)
    action, _ = ctl.predict(np.array([0.0, 0.01, 0.0, 0.0, 0.0]))
    assert action[0] == pytest.approx(4.5475 * 0.01 / 0.2, rel=1e-6)
    action, _ = ctl.predict(np.array([0.0, 0.5, 0.0, 0.0, 0.0]))
    assert action[0] == 1.0


def test_lqr_uses_the_riccati_gain_of_the_reduced_model():
    K = lqr_gain(PUBLISHED_A, PUBLISHED_B2)
    np.testing.assert_allclose(LQRController().K, K[0])
    assert np.max(np.linalg.eigvals(PUBLISHED_A + PUBLISHED_B2 @ K).real) < 0


def test_for_env_reads_the_control_rate_and_torque_limit():
    env = gym.make("FurutaHold-v0", control_hz=200.0, torque_limit=0.3)
    ctl = HInfObserverController.for_env(env)
    assert ctl.dt == 0.005 and ctl.torque_limit == 0.3
    with pytest.raises(TypeError):
        HInfObserverController.for_env(gym.make("CartPole-v1"))


@pytest.mark.parametrize(
    ("make", "error"),
    [
        (lambda: HInfStateFeedback(K=[1.0, 2.0]), ValueError),
        (lambda: HInfStateFeedback(K=[1.0, math.nan, 2.0]), ValueError),
        (lambda: HInfObserverController(a=10.0), ValueError),
        (lambda: HInfObserverController(dt=0.0), ValueError),
        (lambda: ZeroController(torque_limit=-1.0), ValueError),
        (lambda: DisturbanceObserver(cutoff=0.0), ValueError),
    ],
)
def test_bad_constructor_arguments(make, error):
    with pytest.raises(error):
        make()


def test_bad_observations():
    ctl = HInfObserverController()
    with pytest.raises(ValueError, match="shape"):
        ctl.predict(np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        ctl.predict(np.array([0.0, np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match="episode_start"):
        ctl.predict(np.zeros((2, 5)), episode_start=[True])
    with pytest.raises(ValueError, match="shape"):
        DisturbanceObserver().update(np.zeros(3), 0.0)


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync", "async"])
def test_for_env_accepts_a_vector_env_of_any_mode(mode):
    envs = gym.make_vec(
        "FurutaHold-v0", 2, vectorization_mode=mode, control_hz=200.0, torque_limit=0.3
    )
    try:
        ctl = HInfObserverController.for_env(envs)
        assert ctl.dt == 0.005 and ctl.torque_limit == 0.3
        assert DisturbanceObserver.for_env(envs).dt == 0.005
        obs, _ = envs.reset(seed=0)
        for _ in range(3):
            action, _ = ctl.predict(obs)
            assert action.shape == (2, 1)
            obs, *_ = envs.step(action)
    finally:
        envs.close()


@pytest.mark.parametrize(("n", "d", "m"), [(1, 4, 1), (3, 4, 6), (12, 9, 9), (0, 4, 2)])
def test_row_products_is_x_times_m_transposed(n, d, m):
    # The BLAS-free product of a controller's step (baselines.controllers.row_products).
    from baselines.controllers import row_products

    rng = np.random.default_rng(n + d + m)
    X, M = rng.standard_normal((n, d)), rng.standard_normal((m, d))
    out = row_products(X, M)
    assert out.shape == (n, m)
    np.testing.assert_allclose(out, X @ M.T, rtol=1e-13, atol=1e-15)


def test_a_state_space_step_is_its_realization():
    from baselines.controllers import StateSpaceController
    from baselines.lqg import LQGController

    # One step of lqg from a non-zero state: u = Cc ξ + Dc o, ξ⁺ = Ac ξ + Bc o.
    ctrl = LQGController()
    assert isinstance(ctrl, StateSpaceController)
    r = ctrl.realization
    rng = np.random.default_rng(0)
    obs = np.zeros((3, 5))
    obs[:, :4] = 0.01 * rng.standard_normal((3, 4))
    ctrl._start_rows(obs, np.arange(3))
    xi = 0.01 * rng.standard_normal((3, r.order))
    ctrl.xi = xi.copy()
    u = ctrl._torque(obs)
    np.testing.assert_allclose(u, (xi @ r.Cc.T + obs[:, :4] @ r.Dc.T)[:, 0], rtol=1e-12)
    np.testing.assert_allclose(ctrl.xi, xi @ r.Ac.T + obs[:, :4] @ r.Bc.T, rtol=1e-12)
