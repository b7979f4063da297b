import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.params import FurutaParams
from furuta_gym.sensors import SensorConfig, quantize

COUNT = 2 * math.pi / 16000


def rollout(steps: int, seed: int = 0, state=(0.0, 0.0, 0.01, 0.0), **kw):
    env = gym.make("FurutaHold-v0", **kw)
    obs, info = env.reset(seed=seed, options={"state": list(state)})
    observations, states = [obs], [info["state"]]
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
        observations.append(obs)
        states.append(info["state"])
        assert not terminated
    return np.array(observations, dtype=np.float64), np.array(states)


def test_quantize_rounds_to_the_nearest_count():
    assert COUNT == pytest.approx(0.000392, abs=1e-6)  # the paper's figure
    assert quantize(0.4 * COUNT, COUNT) == 0.0
    assert quantize(0.6 * COUNT, COUNT) == pytest.approx(COUNT)
    assert quantize(-0.6 * COUNT, COUNT) == pytest.approx(-COUNT)
    assert quantize(0.123, 0.0) == 0.123


def test_observed_angles_are_whole_encoder_counts():
    obs, states = rollout(30)
    counts = obs[:, :2] / COUNT
    np.testing.assert_allclose(counts, np.round(counts), atol=2e-3)  # float32 rounding
    err = obs[:, 1] - states[:, 2]
    assert np.all(np.abs(err) <= COUNT / 2 + 1e-7)


def test_quantization_off_observes_the_exact_angle():
    obs, states = rollout(10, encoder_counts=0)
    np.testing.assert_array_equal(obs[:, 1], states[:, 2].astype(np.float32))


def test_velocity_estimate_tracks_a_constant_disk_speed():
    # Frictionless disk coasting at 1 rad/s with the pendulum exactly upright.
    obs, states = rollout(40, state=(0.0, 1.0, 0.0, 0.0), params=FurutaParams.table2(c1=0.0))
    np.testing.assert_allclose(states[:, 1], 1.0)
    a = math.exp(-50.0 * 0.01)
    k = np.arange(41)
    # Dirty derivative of a ramp: 1 - a^k (up to quantization noise of one count per step).
    np.testing.assert_allclose(obs[:, 2], 1.0 - a**k, atol=COUNT / 0.01 * (1 - a) * 2)
    assert obs[-1, 2] == pytest.approx(1.0, abs=0.02)


def test_velocity_estimates_never_use_the_true_velocity():
    obs, states = rollout(1, state=(0.0, 2.0, 0.0, -1.0))
    assert obs[0, 2] == 0.0 and obs[0, 3] == 0.0  # nothing measured yet
    assert states[0, 1] == 2.0


@pytest.mark.parametrize("delay", [1, 3])
def test_measurement_delay_in_whole_steps(delay):
    obs, states = rollout(20, measurement_delay=delay, encoder_counts=0)
    # Reading k is the angle of step k - delay (the first ones repeat the initial reading).
    np.testing.assert_array_equal(obs[delay:, 1], states[:-delay, 2].astype(np.float32))
    np.testing.assert_array_equal(obs[:delay, 1], np.float32(states[0, 2]))


def test_angle_noise_is_gaussian_and_seeded():
    kw = {"angle_noise_std": (0.0, 2e-3), "encoder_counts": 0, "state": (0.0, 0.0, 0.0, 0.0)}
    obs, states = rollout(400, **kw)
    again, _ = rollout(400, **kw)
    other, _ = rollout(400, seed=1, **kw)
    np.testing.assert_array_equal(obs, again)
    assert not np.array_equal(obs, other)
    err = obs[:, 1] - states[:, 2]
    assert np.std(err) == pytest.approx(2e-3, rel=0.15)
    assert abs(np.mean(err)) < 3e-4
    np.testing.assert_allclose(obs[:, 0], states[:, 0], atol=1e-6)  # θ1 has no noise here


def test_privileged_observes_the_true_state():
    obs, states = rollout(10, privileged=True)
    np.testing.assert_array_equal(obs[:, :4], states[:, [0, 2, 1, 3]].astype(np.float32))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"encoder_counts": -1}, "encoder_counts"),
        ({"encoder_counts": 1.5}, "encoder_counts"),
        ({"noise_std": -1.0}, "noise"),
        ({"noise_std": (0.1, 0.2, 0.3)}, "noise"),
        ({"delay": 1.5}, "delay"),
        ({"delay": -1}, "delay"),
        ({"velocity_cutoff": 0.0}, "velocity_cutoff"),
    ],
)
def test_bad_sensor_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensorConfig(**kwargs)
