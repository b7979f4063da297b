"""The tracking-aware reward preset of FurutaNav-v0 (issue 24)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401  (registers the envs)
from furuta_gym.config import REWARD_PRESETS, FurutaConfig, RewardWeights


def _step_reward(error_deg: float, **options) -> float:
    """The reward of one zero-torque step of FurutaNav-v0 from upright at rest, the disk
    ``error_deg`` from the operator's target (which starts where the disk starts)."""
    env = gym.make("FurutaNav-v0", init_tilt=1e-9, **options)
    _, info = env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 0.0]})
    assert info["target"] == 0.0
    env.unwrapped.batch.x[0, 0] = math.radians(error_deg)  # move the disk off the target
    _, reward, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert not terminated and info["target"] == 0.0
    return float(reward)


def test_tracking_preset_separates_15_from_10_degrees_in_return():
    """Over a 20 s episode (2000 steps) 15° and 10° of tracking error differ by ~99 of
    return under the preset, against ~15 under the default weights."""
    gap = {}
    for name, options in (("default", {}), ("tracking", {"reward_weights": "tracking"})):
        r15, r10 = _step_reward(15.0, **options), _step_reward(10.0, **options)
        gap[name] = 2000 * (r10 - r15)
    assert gap["default"] == pytest.approx(2000 * 0.5 * (15**2 - 10**2) / 90**2, rel=1e-3)
    assert gap["tracking"] == pytest.approx(2000 * 0.8 * (15**2 - 10**2) / 45**2, rel=1e-3)
    assert gap["tracking"] > 6 * gap["default"]


def test_the_default_reward_is_unchanged_and_bad_presets_are_refused():
    assert FurutaConfig(task="nav").reward_weights == RewardWeights()
    preset = FurutaConfig(task="nav", reward_weights="tracking").reward_weights
    assert preset == RewardWeights(**REWARD_PRESETS["tracking"])
    # a preset is a set of RewardWeights fields; a mapping still overrides single fields
    assert FurutaConfig(task="nav", reward_weights={"track": 0.8}).reward_weights.track == 0.8
    with pytest.raises(ValueError, match="unknown reward_weights preset 'fast'; valid: tracking"):
        FurutaConfig(task="nav", reward_weights="fast")
