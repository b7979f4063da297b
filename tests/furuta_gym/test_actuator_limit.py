"""``actuator_limit_range``: the motor's real torque limit, drawn per episode (issue 24)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from furuta_gym.batch import S_TMAX
from furuta_gym.config import FurutaConfig
from furuta_gym.envs import FurutaEnv


def test_the_limit_is_drawn_per_episode_within_its_range_from_the_seed():
    env = gym.make("FurutaSwingUp-v0", actuator_limit_range=[0.1, 0.2]).unwrapped
    assert env.config.actuator_limit_range == (0.1, 0.2)
    env.reset(seed=3)
    drawn = []
    for _ in range(30):
        env.reset()
        drawn.append(float(env.batch.sens[0, S_TMAX]))
    assert all(0.1 <= d <= 0.2 for d in drawn) and len(set(drawn)) == 30
    again = gym.make("FurutaSwingUp-v0", actuator_limit_range=[0.1, 0.2]).unwrapped
    again.reset(seed=3)
    redrawn = []
    for _ in range(30):
        again.reset()
        redrawn.append(float(again.batch.sens[0, S_TMAX]))
    assert redrawn == drawn


def test_the_motor_saturates_at_the_drawn_limit_and_the_action_keeps_its_scale():
    """T1 = action · torque_limit, clipped to the episode's limit: a full action gives the
    drawn limit, a small one its design torque (the controllers' convention)."""
    env = gym.make("FurutaSwingUp-v0", actuator_limit_range=(0.12, 0.12))
    env.reset(seed=0)
    for action, torque in ((1.0, 0.12), (-1.0, -0.12), (0.3, 0.3 * 0.2), (-0.55, -0.11)):
        _, _, _, _, info = env.step(np.array([action], dtype=np.float32))
        assert info["torque"] == pytest.approx(torque, rel=1e-6)
    plain = gym.make("FurutaSwingUp-v0")
    plain.reset(seed=0)
    _, _, _, _, info = plain.step(np.array([1.0], dtype=np.float32))
    assert info["torque"] == 0.2


def test_without_a_range_the_episodes_are_the_ones_before():
    """No range: nothing is drawn, the motor's limit is torque_limit, so the default streams
    (and every run trained before the option) are unchanged."""
    a = gym.make("FurutaSwingUp-v0")
    b = gym.make("FurutaSwingUp-v0", actuator_limit_range=None)
    np.testing.assert_array_equal(a.reset(seed=7)[0], b.reset(seed=7)[0])
    for k in range(50):
        u = np.array([np.sin(k / 5)], dtype=np.float32)
        np.testing.assert_array_equal(a.step(u)[0], b.step(u)[0])
    assert b.unwrapped.batch.sens[0, S_TMAX] == 0.2


@pytest.mark.parametrize(
    ("limits", "match"),
    [
        ((0.1, 0.3), "at most torque_limit"),
        ((0.0, 0.1), "0 < low <= high"),
        ((0.2, 0.1), "0 < low <= high"),
        ((0.1, float("nan")), "finite"),
        (0.1, "\\(low, high\\)"),
        ((True, 0.1), "two numbers"),
    ],
)
def test_bad_ranges_are_refused(limits, match):
    with pytest.raises(ValueError, match=match):
        FurutaEnv(actuator_limit_range=limits)


def test_a_range_up_to_a_larger_design_limit():
    assert FurutaConfig(torque_limit=0.3, actuator_limit_range=[0.1, 0.3]).actuator_limit_range == (
        0.1,
        0.3,
    )
