import math

import numpy as np
import pytest

import furuta_gym  # noqa: F401
from baselines.controllers import LQRController
from baselines.hinf_pole import HInfPoleController
from baselines.lqg import LQGController
from baselines.swingup import (
    SwingUpController,
    SwingUpV1Controller,
    pendulum_energy,
    switch_initialization,
)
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


@pytest.mark.parametrize(("theta2", "rate2"), [(math.pi - 0.3, 2.0), (-2.5, -3.0), (2.0, 1.0)])
def test_pumping_adds_energy_to_the_real_plant(theta2, rate2):
    """One control step with the pumping torque ends with more pendulum energy than the
    same step with no torque (true plant, privileged observation)."""
    p = FurutaParams.table2()
    energies = []
    for pump in (False, True):
        env = FurutaSwingUpEnv(privileged=True)
        o, _ = env.reset(seed=0, options={"state": [0.0, 0.0, theta2, rate2]})
        ctl = SwingUpController.for_env(env)
        action = ctl.predict(o)[0] if pump else np.zeros(1, dtype=np.float32)
        _, _, _, _, info = env.step(action)
        energies.append(pendulum_energy(p, info["state"][2], info["state"][3]))
    assert energies[1] > energies[0]


def test_hysteresis_switch_to_the_catch_controller():
    ctl = SwingUpController(catch_angle=0.3, release_angle=0.6)
    catch = HInfPoleController()  # the default catch
    for theta2, catching in [(2.0, False), (0.4, False), (0.2, True), (0.5, True), (0.7, False)]:
        o = obs(theta2, rate2=0.5)
        a, _ = ctl.predict(o)
        assert bool(ctl.catching[0]) == catching, theta2
        if catching:
            np.testing.assert_array_equal(a, catch.predict(o)[0])
        else:
            assert not np.array_equal(a, catch.predict(o)[0])
    ctl.reset()
    assert ctl.catching.shape == (0,)


def test_pumping_torque_is_capped_below_a_larger_torque_limit():
    """At 0.3 N·m the pump still stops at pump_limit (0.18 N·m): the law does not grow with
    the env's limit; the catch gets the full limit."""
    ctl = SwingUpController(torque_limit=0.3)
    free = SwingUpController(torque_limit=0.3, pump_limit=10.0)
    o = np.stack([obs(math.pi - 0.3, rate2=3.0, theta1=-10.0), obs(-2.5, rate2=-4.0, rate1=2.0)])
    o = o.astype(np.float64)
    unclipped = free.pump_torque(o)
    assert abs(unclipped[0]) > 0.18 and abs(unclipped[1]) < 0.18
    np.testing.assert_array_equal(ctl.pump_torque(o), np.clip(unclipped, -0.18, 0.18))
    assert abs(ctl.predict(o)[0][0, 0]) == pytest.approx(0.18 / 0.3)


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
    """Nominal plant: up within 4 s (README: 3.68 s over the swingup scenario), in the cable."""
    env = FurutaSwingUpEnv()
    m, terminated = run_episode(SwingUpController.for_env(env), env, 0)
    assert not terminated
    assert m["swung_up"] == 1.0 and m["time_to_upright"] < 4.0
    assert m["max_theta1"] < 360.0


@pytest.mark.parametrize("catch", ["hinf-pole", "lqg"])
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
    ctl, catch = SwingUpController(), HInfPoleController()
    np.testing.assert_array_equal(ctl.discrete_realization().Dc, catch.discrete_realization().Dc)
    assert ctl.discrete_realization().name == "swingup"


def test_bad_arguments():
    with pytest.raises(ValueError, match="shape"):
        SwingUpController().predict(np.zeros(4, dtype=np.float32))
    with pytest.raises(ValueError, match="catch"):
        SwingUpController(catch="hinf")
    with pytest.raises(ValueError, match="release_angle"):
        SwingUpController(catch_angle=0.5, release_angle=0.4)
    with pytest.raises(ValueError, match="v_max"):
        SwingUpController(v_max=math.nan)
    with pytest.raises(ValueError, match="energy_target"):
        SwingUpController(energy_target=-0.1)
    # On FurutaHold-v0's observation (5 columns, |θ2| small) it is its catch controller.
    o = np.array([0.1, 0.05, 0.2, -0.3, 0.0], dtype=np.float32)
    assert FurutaEnv().observation_space.shape == o.shape
    np.testing.assert_array_equal(
        SwingUpController().predict(o)[0], HInfPoleController().predict(o)[0]
    )
    np.testing.assert_array_equal(
        SwingUpV1Controller().predict(o)[0], LQRController().predict(o)[0]
    )
