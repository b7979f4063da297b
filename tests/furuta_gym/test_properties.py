"""Property-based tests (hypothesis): any option, action or seed gives a clear error or finite data.

Bounded to stay fast: a few dozen examples each, a few steps per example.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import Error as GymError
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import furuta_gym  # noqa: F401  (registers the envs)

FAST = settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
    database=None,
)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=10.0),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.booleans(),
    st.none(),
    st.text(max_size=3),
)
OPTIONS = {
    "theta2_limit": st.one_of(numbers, st.floats(0.05, 3.5)),
    "init_tilt": st.one_of(numbers, st.floats(0.0, 0.3)),
    "torque_limit": st.one_of(numbers, st.floats(0.01, 1.0)),
    "control_hz": st.one_of(numbers, st.sampled_from([50.0, 100.0, 200.0, 250.0])),
    "angle_noise_std": st.one_of(numbers, st.floats(0.0, 0.01)),
    "torque_noise_std": st.one_of(numbers, st.floats(0.0, 0.05)),
    "measurement_delay": st.one_of(numbers, st.integers(0, 5)),
    "velocity_cutoff": st.one_of(numbers, st.floats(1.0, 200.0)),
    "privileged": st.one_of(numbers, st.booleans()),
    "commands": st.sampled_from(["none", "pulses", "telegraph", "operator", "bogus", 3]),
}


def _finite(obs) -> bool:
    return bool(np.all(np.isfinite(np.asarray(obs, dtype=np.float64))))


@FAST
@given(options=st.fixed_dictionaries({}, optional=OPTIONS), seed=st.integers(0, 2**31))
def test_any_options_give_a_clear_error_or_finite_observations(options, seed):
    try:
        env = gym.make("FurutaNav-v0", **options)
    except (ValueError, TypeError) as exc:
        assert str(exc)  # a message, not an empty error
        return
    obs, _ = env.reset(seed=seed)
    assert _finite(obs)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        assert _finite(obs) and math.isfinite(reward)
        if terminated or truncated:
            break


actions = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=3),
    st.complex_numbers(max_magnitude=2.0),
    st.booleans(),
    st.text(max_size=2),
    st.none(),
    st.integers(-(10**30), 10**30),
)


@pytest.fixture(scope="module")
def env():
    return gym.make("FurutaHold-v0").unwrapped


@FAST
@given(action=actions)
def test_any_action_gives_a_clear_error_or_a_finite_step(env, action):
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(np.asarray(action) if isinstance(action, list) else action)
    except ValueError as exc:
        assert str(exc)
        return
    assert _finite(obs) and math.isfinite(reward)


seeds = st.one_of(
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True),
    st.text(max_size=2),
    st.none(),
    st.lists(st.one_of(st.integers(-5, 2**40), st.none(), st.floats()), max_size=4),
)


@FAST
@given(seed=seeds)
def test_any_reset_seed_gives_a_clear_error_or_finite_observations(env, seed):
    try:
        obs, _ = env.reset(seed=seed)
    except (ValueError, TypeError, GymError) as exc:
        assert str(exc)
        return
    assert _finite(obs)


@pytest.fixture(scope="module")
def venv():
    return gym.make_vec("FurutaHold-v0", 3, vectorization_mode="vector_entry_point")


@FAST
@given(seed=seeds)
def test_any_vector_seed_gives_a_clear_error_or_finite_observations(venv, seed):
    try:
        obs, _ = venv.reset(seed=seed)
    except (ValueError, TypeError, GymError) as exc:
        assert str(exc)
        return
    assert _finite(obs)
    obs, rewards, *_ = venv.step(np.zeros((3, 1), np.float32))
    assert _finite(obs) and _finite(rewards)
