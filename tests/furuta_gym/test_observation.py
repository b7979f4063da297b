"""The agents' env options: θ1 masking, history, per-episode sensors, the reward's sign."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import furuta_gym  # noqa: F401
from furuta_gym.envs import FurutaEnv
from furuta_gym.observation import AgentObservation

SENSORS = {
    "angle_noise_std": (0.0, 2e-3),
    "measurement_delay": (0, 3),
    "torque_noise_std": (0.0, 0.02),
}


def _torques(steps, seed=0):
    return np.random.default_rng(seed).uniform(-0.3, 0.3, size=steps).astype(np.float32)


def test_history_layout_is_the_documented_one():
    raw = gym.make("FurutaNav-v0")
    hist = gym.make("FurutaNav-v0", history=3, mask_theta1=True)
    assert hist.observation_space.shape == (18,)
    o, _ = raw.reset(seed=3)
    h, _ = hist.reset(seed=3)
    first = o.copy()
    first[0] = 0.0
    np.testing.assert_array_equal(h, np.concatenate([first, first, first, np.zeros(3)]))
    seen, acts = [first], []
    for a in _torques(40):
        o, *_ = raw.step(np.array([a]))
        h, *_ = hist.step(np.array([a]))
        o = o.copy()
        o[0] = 0.0
        seen.insert(0, o)
        acts.insert(0, a)
        past = (seen + [seen[-1]] * 3)[:3]
        expected = np.concatenate([*past, np.array((acts + [0.0] * 3)[:3], dtype=np.float32)])
        np.testing.assert_array_equal(h, expected)
        assert hist.observation_space.contains(h)


def test_actions_in_the_history_are_the_clipped_ones():
    env = gym.make("FurutaHold-v0", history=2)
    env.reset(seed=0)
    obs, *_ = env.step(np.array([3.0], dtype=np.float32))
    assert obs[10] == 1.0 and obs[11] == 0.0


def test_masked_theta1_makes_a_disk_turn_invisible():
    """The offset experiment: one full turn away is the same state for the agent."""
    a = gym.make("FurutaNav-v0", mask_theta1=True, history=2)
    b = gym.make("FurutaNav-v0", mask_theta1=True, history=2)
    oa, _ = a.reset(seed=5, options={"state": [0.0, 0.0, 0.02, 0.0]})
    ob, _ = b.reset(seed=5, options={"state": [2 * math.pi, 0.0, 0.02, 0.0]})
    np.testing.assert_array_equal(oa, ob)
    for u in _torques(200, seed=1):
        oa, ra, *_ = a.step(np.array([u]))
        ob, rb, *_ = b.step(np.array([u]))
        np.testing.assert_array_equal(oa, ob)
        assert ra == pytest.approx(rb, abs=1e-9)  # the operator's target moved with the disk
    unmasked = gym.make("FurutaNav-v0")
    o, _ = unmasked.reset(seed=5, options={"state": [2 * math.pi, 0.0, 0.02, 0.0]})
    assert o[0] == pytest.approx(2 * math.pi, abs=1e-3)


@pytest.mark.parametrize(
    "options",
    [
        {"history": 3, "mask_theta1": True},
        {"history": 3, "mask_theta1": True, "command_filter": 1.0},
        {"history": 1},
        {"sensor_ranges": SENSORS, "param_ranges": {"m_w": (0.015, 0.021)}},
    ],
)
def test_both_env_checkers_pass_without_warnings(options):
    import warnings

    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(FurutaEnv(task="nav", **options), skip_render_check=True)
        sb3_check_env(FurutaEnv(task="nav", **options), warn=True)


def test_sensor_ranges_draw_per_episode_within_their_ranges():
    env = gym.make("FurutaNav-v0", sensor_ranges=SENSORS).unwrapped
    env.reset(seed=0)
    draws = []
    for _ in range(40):
        env.reset()
        draws.append(env.batch.sens[0].copy())
    draws = np.array(draws)
    sig1, sig2, tnoise, delay, tlim = draws.T
    assert np.all(tlim == 0.2)  # torque_limit (no torque_limit_range)
    np.testing.assert_array_equal(sig1, sig2)
    assert np.all((0 <= sig1) & (sig1 <= 2e-3)) and np.all((0 <= tnoise) & (tnoise <= 0.02))
    assert set(delay.tolist()) == {0.0, 1.0, 2.0, 3.0}
    assert len(set(sig1.tolist())) == 40
    # The ring holds the largest delay; a drawn delay really delays the readings.
    assert env.batch.ring.shape[1] >= 4


def test_a_drawn_delay_delays_the_readings_like_the_fixed_option():
    fixed = gym.make("FurutaHold-v0", measurement_delay=2)
    drawn = gym.make("FurutaHold-v0", sensor_ranges={"measurement_delay": (2, 2)})
    o1, _ = fixed.reset(seed=4)
    o2, _ = drawn.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    for u in _torques(50):
        np.testing.assert_array_equal(fixed.step(np.array([u]))[0], drawn.step(np.array([u]))[0])


def test_the_same_seed_draws_the_same_sensors_and_no_ranges_keep_the_old_stream():
    a = gym.make("FurutaNav-v0", sensor_ranges=SENSORS)
    b = gym.make("FurutaNav-v0", sensor_ranges=SENSORS)
    np.testing.assert_array_equal(a.reset(seed=9)[0], b.reset(seed=9)[0])
    np.testing.assert_array_equal(a.unwrapped.batch.sens, b.unwrapped.batch.sens)
    plain = gym.make("FurutaNav-v0").unwrapped
    plain.reset(seed=9)
    assert plain.batch.sens[0].tolist() == [0.0, 0.0, 0.0, 0.0, 0.2]


@pytest.mark.parametrize(
    ("ranges", "match"),
    [
        ({"delay": (0, 1)}, "unknown sensor_ranges key"),
        ({"measurement_delay": (0, 1.5)}, "whole steps"),
        ({"angle_noise_std": (-1e-3, 1e-3)}, "0 <= low <= high"),
        ({"torque_noise_std": (0.02, 0.01)}, "0 <= low <= high"),
        ({"torque_noise_std": (0.0, math.inf)}, "finite"),
        ({"torque_noise_std": 0.01}, "name: \\(low, high\\)"),
    ],
)
def test_bad_sensor_ranges(ranges, match):
    with pytest.raises(ValueError, match=match):
        FurutaEnv(sensor_ranges=ranges)


@pytest.mark.parametrize(
    ("options", "match"),
    [({"history": -1}, "history"), ({"history": 1.5}, "history"), ({"mask_theta1": 1}, "mask")],
)
def test_bad_observation_options(options, match):
    with pytest.raises(ValueError, match=match):
        FurutaEnv(**options)


def test_every_reward_is_in_0_1_so_a_fall_never_pays():
    env = gym.make("FurutaNav-v0", init_tilt=0.3)
    env.reset(seed=0)
    rewards, terminated = [], False
    while not terminated:
        _, r, terminated, truncated, _ = env.step(np.array([1.0], dtype=np.float32))
        rewards.append(r)
        assert not truncated
    assert min(rewards) == 0.0 and max(rewards) <= 1.0  # near the limit the costs exceed 1


def test_agent_observation_resets_rows_independently():
    agent = AgentObservation(2, mask_theta1=False, history=2)
    raw = np.arange(10, dtype=np.float32).reshape(2, 5)
    agent.reset(None, raw)
    agent.push(raw + 1, np.array([0.5, -0.5]))
    agent.reset([1], raw[[1]] * 0)
    np.testing.assert_array_equal(agent.obs[0], np.r_[raw[0] + 1, raw[0], 0.5, 0.0])
    np.testing.assert_array_equal(agent.obs[1], np.zeros(12))


# --------------------------------------------------------------- the filtered command
def test_the_filtered_command_by_hand():
    """A press from rest: f_n = 1 - exp(-n Δt / τ_c) (the lag's step response, sampled);
    a release decays it by exp(-Δt / τ_c) a step; a reset restarts it at the command."""
    tau, dt = 0.5, 0.01
    agent = AgentObservation(2, history=0, command_filter=tau, dt=dt)
    assert agent.size == 6 and not agent.identity
    raw = np.zeros((2, 5), dtype=np.float32)
    agent.reset(None, raw)
    assert agent.obs[:, 5].tolist() == [0.0, 0.0]
    raw[:, 4] = [1.0, -1.0]
    for n in range(1, 101):
        agent.push(raw, np.zeros(2))
        expected = 1.0 - math.exp(-n * dt / tau)
        np.testing.assert_allclose(agent.obs[:, 5], [expected, -expected], rtol=1e-6)
        np.testing.assert_array_equal(agent.obs[:, :5], raw)  # the raw part unchanged
    peak = 1.0 - math.exp(-100 * dt / tau)  # 0.8647
    raw[:, 4] = 0.0
    for _ in range(50):
        agent.push(raw, np.zeros(2))
    decayed = peak * math.exp(-50 * dt / tau)
    np.testing.assert_allclose(agent.obs[:, 5], [decayed, -decayed], rtol=1e-6)
    raw[1, 4] = 1.0  # row 1 starts a new episode during a press: the filter starts at rest there
    agent.reset([1], raw[[1]])
    assert agent.obs[1, 5] == 1.0
    np.testing.assert_allclose(agent.obs[0, 5], peak * math.exp(-0.5 / tau), rtol=1e-6)


def test_the_filtered_command_follows_the_env_and_leaves_the_rest_unchanged():
    """On the operator: the last entry is the recursion on the raw command; the others
    are the observation without the option, bit for bit."""
    tau = 1.0
    plain = gym.make("FurutaNav-v0", history=3, mask_theta1=True)
    filt = gym.make("FurutaNav-v0", history=3, mask_theta1=True, command_filter=tau)
    assert filt.observation_space.shape == (19,)
    assert filt.unwrapped.config.command_filter == tau
    a = math.exp(-filt.unwrapped.config.dt / tau)
    o, _ = plain.reset(seed=3)
    h, _ = filt.reset(seed=3)
    f, presses = float(o[4]), 0
    for u in _torques(600):
        np.testing.assert_array_equal(h[:18], o)
        assert h[18] == np.float32(f)
        assert filt.observation_space.contains(h)
        o, *_ = plain.step(np.array([u]))
        h, *_ = filt.step(np.array([u]))
        f = a * f + (1 - a) * float(o[4])
        presses += o[4] != 0
    assert presses > 50  # the operator pressed


def test_command_filter_zero_is_todays_observation_and_options():
    from furuta_gym.observation import observation_options

    a = gym.make("FurutaNav-v0", history=2, mask_theta1=True)
    b = gym.make("FurutaNav-v0", history=2, mask_theta1=True, command_filter=0.0)
    assert a.observation_space == b.observation_space
    np.testing.assert_array_equal(a.reset(seed=1)[0], b.reset(seed=1)[0])
    for u in _torques(100):
        np.testing.assert_array_equal(a.step(np.array([u]))[0], b.step(np.array([u]))[0])
    assert observation_options({"history": 2, "command_filter": 0}) == {
        "mask_theta1": False,
        "history": 2,
    }
    assert observation_options({"command_filter": 2})["command_filter"] == 2.0


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf, True, "1", 1e6])
def test_bad_command_filter(bad):
    with pytest.raises(ValueError, match="command_filter"):
        FurutaEnv(task="nav", command_filter=bad)


def test_a_command_filter_needs_the_control_period():
    with pytest.raises(ValueError, match="control period"):
        AgentObservation(1, command_filter=1.0)
