"""``torque_limit_range``: the torque limit drawn per episode (issue 24, item 4)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from furuta_gym.batch import S_TLIM
from furuta_gym.envs import FurutaEnv


def _limits(env, seed: int, n: int) -> list[float]:
    env.reset(seed=seed)
    drawn = []
    for _ in range(n):
        env.reset()
        drawn.append(float(env.batch.sens[0, S_TLIM]))
    return drawn


def test_the_limit_is_drawn_per_episode_within_its_range_from_the_seed():
    env = gym.make("FurutaSwingUp-v0", torque_limit_range=[0.1, 0.3]).unwrapped
    assert env.config.torque_limit_range == (0.1, 0.3)
    drawn = _limits(env, 3, 30)
    assert all(0.1 <= d <= 0.3 for d in drawn) and len(set(drawn)) == 30
    assert min(drawn) < 0.15 and max(drawn) > 0.25
    again = gym.make("FurutaSwingUp-v0", torque_limit_range=[0.1, 0.3]).unwrapped
    assert _limits(again, 3, 30) == drawn


@pytest.mark.parametrize("limit", [0.1, 0.3])
def test_a_drawn_limit_plays_as_the_fixed_option(limit):
    """torque_limit_range (v, v) is the episode of torque_limit=v (the swingup_torque
    scenarios' option), but for the draw it takes from the stream: the applied torque, the
    reward (its effort term relative to the limit), the observations."""
    fixed = gym.make("FurutaSwingUp-v0", torque_limit=limit)
    drawn = gym.make("FurutaSwingUp-v0", torque_limit_range=(limit, limit))
    fixed.reset(seed=4)
    drawn.reset(seed=4)
    state = np.array([0.1, 0.0, 3.0, 0.5])
    for env in (fixed, drawn):  # the same start (the draw shifted the tilt's stream)
        env.unwrapped.batch.reset_env(0, np.random.default_rng(1), state)
    torques = []
    for k in range(80):
        u = np.array([np.sin(k / 7) * 1.2], dtype=np.float32)
        a, b = fixed.step(u), drawn.step(u)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1] and a[4]["torque"] == b[4]["torque"]
        torques.append(b[4]["torque"])
    assert max(np.abs(torques)) == pytest.approx(limit)


def test_the_torque_noise_is_clipped_to_the_drawn_limit():
    env = gym.make("FurutaSwingUp-v0", torque_limit_range=(0.1, 0.12), torque_noise_std=0.05)
    env.reset(seed=2)
    limit = float(env.unwrapped.batch.sens[0, S_TLIM])
    torques = [env.step(np.array([1.0], dtype=np.float32))[4]["torque"] for _ in range(60)]
    assert max(torques) == limit and min(torques) < limit - 0.02


def test_without_a_range_the_episodes_are_the_ones_before():
    """No range: nothing is drawn and the limit is torque_limit, so the default streams (and
    every run trained before the option) are unchanged."""
    a = gym.make("FurutaSwingUp-v0")
    b = gym.make("FurutaSwingUp-v0", torque_limit_range=None)
    np.testing.assert_array_equal(a.reset(seed=7)[0], b.reset(seed=7)[0])
    for k in range(50):
        u = np.array([np.sin(k / 5)], dtype=np.float32)
        np.testing.assert_array_equal(a.step(u)[0], b.step(u)[0])
    assert b.unwrapped.batch.sens[0, S_TLIM] == 0.2


@pytest.mark.parametrize(
    ("limits", "match"),
    [
        ((0.0, 0.1), "0 < low <= high"),
        ((0.2, 0.1), "0 < low <= high"),
        ((0.1, float("nan")), "finite"),
        (0.1, "\\(low, high\\)"),
        ((True, 0.1), "two numbers"),
    ],
)
def test_bad_ranges_are_refused(limits, match):
    with pytest.raises(ValueError, match=match):
        FurutaEnv(torque_limit_range=limits)
