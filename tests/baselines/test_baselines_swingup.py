import math

import numpy as np
import pytest

import furuta_gym  # noqa: F401
from baselines.controllers import LQRController
from baselines.hinf_pole import HInfPoleController
from baselines.lqg import LQGController
from baselines.swingup import (
    CATCH_LQG_DESIGN,
    CatchLQG,
    SwingUpController,
    SwingUpV1Controller,
    pendulum_energy,
    reduced_energy,
    switch_initialization,
)
from furuta_gym.dynamics import C_H, C_J1BAR, C_JXBAR, C_JY, coefficients
from furuta_gym.envs import FurutaEnv, FurutaSwingUpEnv
from furuta_gym.metrics import TraceRecorder, episode_metrics
from furuta_gym.params import FurutaParams


def obs(theta2, rate2=0.0, theta1=0.0, rate1=0.0):
    return np.array(
        [theta1, theta2, rate1, rate2, 0.0, math.sin(theta2), math.cos(theta2)], dtype=np.float32
    )


def test_energy_is_zero_upright_and_minus_2mgl_hanging():
    p = FurutaParams.table2()
    assert pendulum_energy(p, 0.0, 0.0) == 0.0
    assert pendulum_energy(p, math.pi, 0.0) == pytest.approx(-2 * p.mgl)
    assert pendulum_energy(p, math.pi, 2.0) == pytest.approx(-2 * p.mgl + 2 * p.Jz_bar)


def test_reduced_energy_is_conserved_by_the_free_plant():
    """With no torque and no friction the disk's momentum p1 is conserved; started at p1 = 0,
    the reduced energy of the true plant stays put over a swing while the pendulum-only
    energy ½ J̄z θ̇2² + m g l_cg (cos θ2 − 1) does not (the disk trades it back and forth)."""
    p = FurutaParams.table2().replace(c1=0.0)
    c = coefficients(p)
    th2, w2 = 2.0, 3.0
    m11 = c[C_J1BAR] + c[C_JXBAR] * math.sin(th2) ** 2 + c[C_JY] * math.cos(th2) ** 2
    w1 = -c[C_H] * math.cos(th2) * w2 / m11  # p1 = m11 θ̇1 + h cos θ2 θ̇2 = 0
    env = FurutaSwingUpEnv(params=p, privileged=True)
    env.reset(seed=0, options={"state": [0.0, w1, th2, w2]})
    reduced, plain = [], []
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        x = info["state"]
        reduced.append(reduced_energy(c, x[2], x[3]))
        plain.append(pendulum_energy(p, x[2], x[3]) / p.mgl)
    assert reduced_energy(c, 0.0, 0.0) == 0.0
    assert reduced_energy(c, math.pi, 0.0) == pytest.approx(-2.0)
    assert np.ptp(reduced) < 1e-4
    assert np.ptp(plain) > 0.05


@pytest.mark.parametrize(("theta2", "rate2"), [(math.pi - 0.3, 2.0), (-2.5, -3.0), (2.0, 1.0)])
def test_pumping_adds_reduced_energy_to_the_real_plant(theta2, rate2):
    """One control step with the pumping torque ends with more reduced energy (true plant)
    than the same step with no torque: the pump's sign needs no model."""
    c = coefficients(FurutaParams.table2())
    energies = []
    for pump in (False, True):
        env = FurutaSwingUpEnv(privileged=True)
        o, _ = env.reset(seed=0, options={"state": [0.0, 0.0, theta2, rate2]})
        ctl = SwingUpController.for_env(env)
        action = ctl.predict(o)[0] if pump else np.zeros(1, dtype=np.float32)
        _, _, _, _, info = env.step(action)
        energies.append(reduced_energy(c, info["state"][2], info["state"][3]))
    assert energies[1] > energies[0]


def test_hysteresis_switch_to_the_catch_controller():
    ctl = SwingUpController(catch="hinf-pole", catch_angle=0.3, release_angle=0.6)
    catch = HInfPoleController()
    for theta2, catching in [(2.0, False), (0.4, False), (0.2, True), (0.5, True), (0.7, False)]:
        o = obs(theta2, rate2=-0.5)
        a, _ = ctl.predict(o)
        assert bool(ctl.catching[0]) == catching, theta2
        if catching:
            np.testing.assert_array_equal(a, catch.predict(o)[0])
        else:
            assert not np.array_equal(a, catch.predict(o)[0])
    ctl.reset()
    assert ctl.catching.shape == (0,) and ctl.held_energy.shape == (0,)


def test_the_energy_is_read_near_the_top_and_held_below():
    """Below cos θ2 = hold_cos the law pumps on the last reading from above: a fast
    pendulum low in the swing, whose live reading is past the target, is still pumped at
    full torque after a low reading higher up, and braked by a fresh controller."""
    high = obs(1.5, rate2=1.0)  # cos θ2 = 0.07 > -0.37: read, E_r ≈ -0.9
    low = obs(2.8, rate2=-15.0)  # cos θ2 = -0.94: not read; live E_r ≈ +0.6
    c = coefficients(FurutaParams.table2())
    assert reduced_energy(c, 2.8, -15.0) > 0.3 and reduced_energy(c, 1.5, 1.0) < -0.8
    ctl = SwingUpController(k_p=0.0, k_d=0.0)
    ctl.predict(high)
    a, _ = ctl.predict(low)
    assert ctl.held_energy[0] == pytest.approx(float(reduced_energy(c, 1.5, 1.0)))
    assert a[0] == pytest.approx(-1.0)  # sign(−θ̇2 cos θ2) = −1: full pumping
    fresh = SwingUpController(k_p=0.0, k_d=0.0)
    b, _ = fresh.predict(low)  # its first reading is the live one
    assert b[0] > 0.0


def test_pumping_torque_law_and_amplitude():
    """T1 = T_p sat(k_E (E0 − E)) sign(−θ̇2 cos θ2) − k_p θ1 − k_d θ̇1, T_p the env's limit
    unless pump_limit is smaller; clipped to the limit."""
    c = coefficients(FurutaParams.table2())
    o = np.stack([obs(1.0, rate2=-2.0, theta1=0.5, rate1=1.0), obs(0.4, rate2=3.0)])
    o = o.astype(np.float64)
    for limit, cap, amplitude in [(0.3, None, 0.3), (0.3, 0.18, 0.18), (0.15, 0.18, 0.15)]:
        ctl = SwingUpController(torque_limit=limit, pump_limit=cap)
        assert ctl.pump_amplitude == amplitude
        ctl.held_energy = reduced_energy(c, o[:, 1], o[:, 3])
        e = reduced_energy(c, o[:, 1], o[:, 3])
        gain = np.clip(ctl.k_energy * (ctl.energy_target - e), -1, 1)
        direction = np.where(-o[:, 3] * np.cos(o[:, 1]) >= 0, 1.0, -1.0)
        expected = amplitude * gain * direction - (ctl.k_p * o[:, 0] + ctl.k_d * o[:, 2])
        np.testing.assert_allclose(ctl.pump_torque(o), np.clip(expected, -limit, limit))


def run_episode(ctl, env, seed):
    rec = TraceRecorder.for_env(env, horizon=1000)
    o, _ = env.reset(seed=seed)
    ctl.reset()
    for _ in range(1000):
        o, _, terminated, _, info = env.step(ctl.predict(o)[0])
        rec.record(info)
        if terminated:
            break
    return episode_metrics(rec.trace(terminated)), terminated


def test_swings_up_and_holds_within_the_cable_limit():
    """Nominal plant: up within 3 s (README: 2.5 s over the swingup scenario), in the cable."""
    env = FurutaSwingUpEnv()
    m, terminated = run_episode(SwingUpController.for_env(env), env, 0)
    assert not terminated
    assert m["swung_up"] == 1.0 and m["time_to_upright"] < 3.0
    assert m["max_theta1"] < 360.0


@pytest.mark.parametrize(
    "changes",
    [{"m_a": 0.02, "y_a": 0.30}, {"m_a": 0.02, "y_a": 0.30, "R_h": 0.75 * 0.194}, {"m_w": 0.0135}],
)
def test_swings_up_a_plant_it_was_not_designed_on(changes):
    """The magnets' 20 g attachment at 0.30 m (m g l_cg +41 %), with a 25 % shorter arm too,
    or a 25 % lighter weight: the law pumps on the sign of −θ̇2 cos θ2 and reads its energy
    near the top, so the model error does not stop it; the first design's PFL stalled on
    such heavy draws."""
    env = FurutaSwingUpEnv(params=FurutaParams.table2().replace(**changes))
    m, terminated = run_episode(SwingUpController.for_env(env), env, 2)
    assert not terminated and m["swung_up"] == 1.0 and m["max_theta1"] < 360.0


@pytest.mark.parametrize("catch", ["lqg-catch", "hinf-pole", "lqg"])
def test_swings_up_with_two_steps_of_measurement_delay(catch):
    """20 ms of delay: the delay-tolerant catch holds (the old lqr catch does not: v1)."""
    env = FurutaSwingUpEnv(measurement_delay=2)
    m, terminated = run_episode(SwingUpController.for_env(env, catch=catch), env, 1)
    assert not terminated and m["swung_up"] == 1.0 and m["max_theta1"] < 360.0
    m, _ = run_episode(SwingUpV1Controller.for_env(env), env, 1)
    assert m["swung_up"] == 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_respects_the_cable_at_0_3_Nm(seed):
    env = FurutaSwingUpEnv(torque_limit=0.3)
    m, terminated = run_episode(SwingUpController.for_env(env), env, seed)
    assert not terminated and m["max_theta1"] < 360.0 and m["swung_up"] == 1.0


def test_lqg_catch_state_initialized_at_the_switch_from_the_measurements():
    """Entering the catch, an LQG's state is the measured one advanced by its design delay
    (2 steps), with the readings in transit in between; it runs only while catching."""
    M = switch_initialization(8, 0.01)
    o = np.array([0.1, 0.2, 1.0, -2.0])  # θ1, θ2, θ̇1, θ̇2
    np.testing.assert_allclose(M @ o, [0.12, 1.0, 0.16, -2.0, 0.11, 0.18, 0.1, 0.2])
    with pytest.raises(ValueError, match="order 5"):
        switch_initialization(5, 0.01)
    ctl = SwingUpController(catch="lqg")
    r = LQGController().realization
    pump = obs(2.0, rate2=1.0)
    ctl.predict(pump)
    assert not ctl.catching[0]
    up = obs(0.2, rate2=-2.0, theta1=0.1, rate1=1.0)
    a, _ = ctl.predict(up)
    xi0 = switch_initialization(r.order, 0.01) @ up[:4].astype(np.float64)
    expected = (r.Cc @ xi0 + r.Dc @ up[:4].astype(np.float64))[0] / 0.2
    assert a[0] == pytest.approx(np.clip(expected, -1, 1), rel=1e-6)
    np.testing.assert_allclose(ctl.xi[0], r.Ac @ xi0 + r.Bc @ up[:4].astype(np.float64))


def test_certified_as_its_catch():
    ctl, catch = SwingUpController(), CatchLQG()
    for part in ("Ac", "Bc", "Cc", "Dc"):
        np.testing.assert_array_equal(
            getattr(ctl.discrete_realization(), part), getattr(catch.discrete_realization(), part)
        )
    assert ctl.discrete_realization().name == "swingup"
    # lqg's design with heavier Kalman weights and 1 step of delay: order 4 + 2·1, same gain
    assert CATCH_LQG_DESIGN["delay"] == 1 and catch.realization.order == 6
    assert catch.realization.order < LQGController().realization.order


@pytest.mark.parametrize("catch", ["lqg-catch", "lqg", "hinf-pole"])
def test_every_catch_swings_up_the_nominal_plant(catch):
    env = FurutaSwingUpEnv(measurement_delay=1)
    m, terminated = run_episode(SwingUpController.for_env(env, catch=catch), env, 3)
    assert not terminated and m["swung_up"] == 1.0


def test_bad_arguments():
    with pytest.raises(ValueError, match="shape"):
        SwingUpController().predict(np.zeros(4, dtype=np.float32))
    with pytest.raises(ValueError, match="catch"):
        SwingUpController(catch="hinf")
    with pytest.raises(ValueError, match="release_angle"):
        SwingUpController(catch_angle=0.5, release_angle=0.4)
    with pytest.raises(ValueError, match="k_energy"):
        SwingUpController(k_energy=math.nan)
    with pytest.raises(ValueError, match="energy_target"):
        SwingUpController(energy_target=-0.1)
    with pytest.raises(ValueError, match="pump_limit"):
        SwingUpController(pump_limit=-0.1)
    with pytest.raises(ValueError, match="hold_cos"):
        SwingUpController(hold_cos=1.0)
    with pytest.raises(ValueError, match="hold_cos"):
        SwingUpController(hold_cos="0")
    # On FurutaHold-v0's observation (5 columns, |θ2| small) it is its catch controller.
    o = np.array([0.1, 0.05, 0.2, -0.3, 0.0], dtype=np.float32)
    assert FurutaEnv().observation_space.shape == o.shape
    np.testing.assert_array_equal(
        SwingUpController(catch="hinf-pole").predict(o)[0], HInfPoleController().predict(o)[0]
    )
    ctl = SwingUpController()
    ctl.predict(o)
    assert ctl.catching[0]
    np.testing.assert_array_equal(
        SwingUpV1Controller().predict(o)[0], LQRController().predict(o)[0]
    )
