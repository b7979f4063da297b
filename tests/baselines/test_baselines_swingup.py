import math

import numpy as np
import pytest

import furuta_gym  # noqa: F401
from baselines.controllers import LQRController
from baselines.swingup import SwingUpController, pendulum_energy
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
    lqr = LQRController()
    for theta2, catching in [(2.0, False), (0.4, False), (0.2, True), (0.5, True), (0.7, False)]:
        o = obs(theta2, rate2=0.5)
        a, _ = ctl.predict(o)
        assert bool(ctl.catching[0]) == catching, theta2
        if catching:
            np.testing.assert_array_equal(a, lqr.predict(o)[0])
    ctl.reset()
    assert ctl.catching.shape == (0,)


def test_swings_up_and_holds_within_the_cable_limit():
    env = FurutaSwingUpEnv()
    ctl = SwingUpController.for_env(env)
    rec = TraceRecorder.for_env(env, horizon=1000)
    o, _ = env.reset(seed=0)
    for _ in range(1000):
        o, _, terminated, _, info = env.step(ctl.predict(o)[0])
        rec.record(info)
        assert not terminated
    m = episode_metrics(rec.trace(False))
    assert m["swung_up"] == 1.0 and m["time_to_upright"] < 5.0
    assert m["max_theta1"] < 360.0


def test_bad_arguments():
    with pytest.raises(ValueError, match="shape"):
        SwingUpController().predict(np.zeros(4, dtype=np.float32))
    with pytest.raises(ValueError, match="catch"):
        SwingUpController(catch="hinf")
    with pytest.raises(ValueError, match="release_angle"):
        SwingUpController(catch_angle=0.5, release_angle=0.4)
    with pytest.raises(ValueError, match="v_max"):
        SwingUpController(v_max=math.nan)
    # On FurutaHold-v0's observation (5 columns, |θ2| small) it is its catch controller.
    o = np.array([0.1, 0.05, 0.2, -0.3, 0.0], dtype=np.float32)
    assert FurutaEnv().observation_space.shape == o.shape
    np.testing.assert_array_equal(SwingUpController().predict(o)[0], LQRController().predict(o)[0])
