"""The fast paths of issue 6 give exactly what the plain ones gave.

* ``commands.uniform`` is ``Generator.uniform`` bit for bit, also from block draws;
* the block draws of ``draw_schedule`` consume the random stream exactly as
  drawing number by number did (same schedule, same generator state after);
* ``FurutaBatch.reset_envs`` on many rows equals ``reset_env`` row by row.
"""

import numpy as np
import pytest

from furuta_gym.batch import FurutaBatch
from furuta_gym.commands import OperatorConfig, PulsesConfig, draw_schedule, uniform
from furuta_gym.config import FurutaConfig


@pytest.mark.parametrize(("low", "high"), [(0.0, 1.0), (-0.05, 0.05), (5.0, 8.0), (0.3, 0.7)])
def test_uniform_is_numpys_uniform_bit_for_bit(low, high):
    a, b = np.random.default_rng(1), np.random.default_rng(1)
    drawn = [uniform(a, low, high) for _ in range(2000)]
    assert drawn == [b.uniform(low, high) for _ in range(2000)]
    block = a.random(500).tolist()
    assert [uniform(a, low, high, r) for r in block] == [b.uniform(low, high) for _ in range(500)]


def _pulses_one_by_one(config, rng):
    events, t, k = [], config.start, 0
    while t < config.horizon:
        press = config.press + config.jitter * rng.uniform(-1.0, 1.0)
        pause = config.pause + config.jitter * rng.uniform(-1.0, 1.0)
        events += [(t, config.pattern[k % len(config.pattern)]), (t + press, 0.0)]
        t += press + pause
        k += 1
    return np.array(events).reshape(-1, 2)


def _operator_one_by_one(config, rng):
    target, events = 0.0, [(0.0, 0.0)]
    t = rng.uniform(*config.first_step)
    while t < config.horizon:
        jump = rng.uniform(*config.step)
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        if abs(target + sign * jump) > config.max_excursion:
            sign = -sign
        target += sign * jump
        events.append((t, target))
        t += rng.uniform(*config.hold)
    return np.array(events).reshape(-1, 2)


@pytest.mark.parametrize(
    ("source", "config", "reference"),
    [
        ("pulses", PulsesConfig(), _pulses_one_by_one),
        ("pulses", PulsesConfig(jitter=0.0, pause=0.0, horizon=30.0), _pulses_one_by_one),
        ("operator", OperatorConfig(), _operator_one_by_one),
        ("operator", OperatorConfig(hold=(1.0, 1.0), horizon=30.0), _operator_one_by_one),
        ("operator", OperatorConfig(first_step=(0.0, 0.5), horizon=3.0), _operator_one_by_one),
    ],
)
def test_block_draws_follow_the_one_by_one_stream(source, config, reference):
    for seed in range(300):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        np.testing.assert_array_equal(draw_schedule(source, config, a), reference(config, b))
        assert a.random() == b.random()  # the same numbers were consumed


def _batch_arrays(batch):
    names = ("coef", "mag", "x", "fs", "ist", "sched", "ring", "noise", "obs")
    return {name: getattr(batch, name) for name in names}


@pytest.mark.parametrize(
    "options",
    [
        {"task": "hold"},
        {
            "task": "nav",
            "angle_noise_std": 1e-3,
            "torque_noise_std": 1e-3,
            "measurement_delay": 2,
            "param_ranges": {"m_w": (0.015, 0.021), "w0": (3e-3, 7e-3)},
        },
        {"task": "nav", "commands": "pulses"},
    ],
)
def test_reset_envs_equals_reset_env_row_by_row(options):
    config = FurutaConfig(**options)
    n = 6
    together, alone = FurutaBatch(config, n), FurutaBatch(config, n)
    rows = [4, 1, 3]
    states = np.array([[0.1, 0.0, 0.02, 0.0], [0.0, 0.5, -0.01, 0.1], [2.0, 0.0, 0.0, 0.0]])
    for start in (None, states):
        together.reset_envs(rows, [np.random.default_rng(10 + i) for i in rows], start)
        for k, i in enumerate(rows):
            alone.reset_env(i, np.random.default_rng(10 + i), None if start is None else start[k])
        assert not together.steps[rows].any()
        expected = _batch_arrays(alone)
        for name, value in _batch_arrays(together).items():
            np.testing.assert_array_equal(value, expected[name], err_msg=name)
        together.step(np.full(n, 0.1))
        alone.step(np.full(n, 0.1))
        np.testing.assert_array_equal(together.obs, alone.obs)


def test_reset_envs_needs_one_generator_per_row():
    batch = FurutaBatch(FurutaConfig(), 3)
    with pytest.raises(ValueError, match="one generator"):
        batch.reset_envs([0, 1], [np.random.default_rng(0)])
