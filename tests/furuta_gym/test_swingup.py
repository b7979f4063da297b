"""FurutaSwingUp-v0: the hanging start, the wrapped observation, the cable limit, the reward."""

import math

import gymnasium as gym
import numpy as np
import pytest

import furuta_gym  # noqa: F401
from furuta_gym.batch import wrap_angle
from furuta_gym.envs import FurutaEnv, FurutaSwingUpEnv


def test_starts_hanging_at_rest_with_a_small_seeded_perturbation():
    env = gym.make("FurutaSwingUp-v0")
    tilts = []
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        th1, dth1, th2, dth2 = info["state"]
        assert th1 == dth1 == dth2 == 0.0
        assert abs(th2 - math.pi) <= 0.05
        tilts.append(th2 - math.pi)
        assert obs[2] == obs[3] == 0.0 and obs[6] < -0.99  # at rest, cos θ2 ≈ -1
    assert np.std(tilts) > 0.01  # the perturbation differs between seeds
    assert env.reset(seed=3)[1]["state"][2] == env.reset(seed=3)[1]["state"][2]


def test_zero_torque_hanging_pendulum_stays_down_and_is_truncated_at_10_s():
    env = gym.make("FurutaSwingUp-v0")
    env.reset(seed=0)
    steps, rewards = 0, []
    while True:
        _, r, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        steps += 1
        rewards.append(r)
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 1000
    assert abs(info["state"][2] - math.pi) < 0.06  # a free pendulum keeps swinging low
    assert max(rewards) < 0.001 and min(rewards) >= 0.0  # hanging: height ≈ 0


def test_observation_is_continuous_across_pi():
    env = FurutaSwingUpEnv(privileged=True)
    # Spin the pendulum over the bottom (θ2 = π) from both sides.
    for rate in (4.0, -4.0):
        obs, _ = env.reset(
            seed=0, options={"state": [0.0, 0.0, math.pi - 0.1 * np.sign(rate), rate]}
        )
        prev = obs
        crossed = False
        for _ in range(10):
            obs, *_ = env.step(np.zeros(1, dtype=np.float32))
            assert env.observation_space.contains(obs)
            assert -math.pi <= obs[1] < math.pi
            crossed |= abs(obs[1] - prev[1]) > math.pi  # the wrapped angle jumps by 2π ...
            # ... but sin and cos do not, and they are those of θ2
            assert abs(obs[5] - prev[5]) < 0.1 and abs(obs[6] - prev[6]) < 0.1
            th2 = env.unwrapped.batch.x[0, 2]
            assert obs[5] == pytest.approx(math.sin(th2), abs=1e-6)
            assert obs[6] == pytest.approx(math.cos(th2), abs=1e-6)
            prev = obs
        assert crossed


def test_measured_velocity_has_no_jump_at_the_wrap():
    env = FurutaSwingUpEnv()  # encoder readings and the velocity filter
    env.reset(seed=0, options={"state": [0.0, 0.0, math.pi - 0.2, 4.0]})
    for _ in range(30):
        obs, *_ = env.step(np.zeros(1, dtype=np.float32))
        assert 0.5 < obs[3] < 6.0  # the estimate follows the true rate through ±π


def test_wrap_angle():
    for theta, wrapped in [
        (0.0, 0.0),
        (math.pi, -math.pi),
        (-math.pi, -math.pi),
        (7.0, 7.0 - 2 * math.pi),
    ]:
        assert wrap_angle(theta) == pytest.approx(wrapped)
    assert wrap_angle(3 * math.pi - 0.1) == pytest.approx(math.pi - 0.1)


def test_cable_limit_terminates_and_theta2_does_not():
    env = gym.make("FurutaSwingUp-v0")
    env.reset(seed=0)
    for _ in range(500):
        *_, terminated, _, info = env.step(np.ones(1, dtype=np.float32))
        if terminated:
            break
    assert terminated and abs(info["state"][0]) > 2 * math.pi
    assert abs(info["state"][0]) < 2 * math.pi + 0.3  # at the first step beyond the limit
    # A pendulum falling from upright is not an end: it may be swung up again.
    env = gym.make("FurutaSwingUp-v0", theta1_limit=1e3)
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.3, 0.0]})
    for _ in range(100):
        *_, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert not terminated
    assert abs(info["state"][2]) > 1.0


def test_reward_follows_the_documented_formula():
    env = gym.make("FurutaSwingUp-v0", commands="operator", theta1_limit=1e3)
    env.reset(seed=1, options={"state": [0.2, 0.5, 0.4, -1.0]})
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-1, 1, size=1).astype(np.float32)
        _, r, _, _, info = env.step(a)
        th1, dth1, th2, _ = info["state"]
        height = 1 - 0.5 * (1 - math.cos(th2))
        penalty = 0.05 * min(1, (dth1 / 10) ** 2) + 0.05 * (info["torque"] / 0.2) ** 2
        penalty += 0.5 * min(1, ((th1 - info["target"]) / (math.pi / 2)) ** 2)
        assert r == pytest.approx(max(0.0, height * (1 - penalty)), rel=1e-12, abs=1e-12)
    # Upright at rest, no torque: the best reward.
    env = gym.make("FurutaSwingUp-v0")
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 0.0]})
    assert env.step(np.zeros(1, dtype=np.float32))[1] == pytest.approx(1.0, abs=1e-9)


def test_coils_act_only_when_the_pendulum_is_up():
    for th2, acts in [(0.0, True), (math.pi, False), (1.0, False), (2 * math.pi + 0.1, True)]:
        env = FurutaSwingUpEnv(commands="manual", theta1_limit=1e3)
        env.reset(seed=0, options={"state": [0.0, 0.0, th2, 0.0]})
        env.set_command(1)
        env.step(np.zeros(1, dtype=np.float32))
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert (info["pendulum_torque"] > 0.0) == acts, th2


def test_task_is_fixed_and_hold_env_unchanged():
    with pytest.raises(ValueError, match="swingup"):
        FurutaSwingUpEnv(task="hold")
    hold = FurutaEnv()
    assert hold.observation_space.shape == (5,) and hold.config.theta1_limit == math.inf
    assert FurutaSwingUpEnv().config.theta1_limit == 2 * math.pi
