import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import furuta_gym
from furuta_gym.envs import FurutaEnv

ENV_IDS = list(furuta_gym.ENV_IDS)
NOISY = {
    "angle_noise_std": 1e-3,
    "torque_noise_std": 1e-3,
    "measurement_delay": 1,
    "param_ranges": {"m_w": (0.015, 0.021), "J1": (0.0025, 0.0035), "w0": (3e-3, 7e-3)},
}


def rollout(env, seed, steps=150, action_seed=0):
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, info)]
    for _ in range(steps):
        result = env.step(rng.uniform(-0.3, 0.3, size=1).astype(np.float32))
        out.append(result)
        if result[2] or result[3]:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info))
    return out


def assert_same(a, b):
    assert len(a) == len(b)
    for (o1, r1, t1, u1, i1), (o2, r2, t2, u2, i2) in zip(a, b, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, u1) == (r2, t2, u2)
        np.testing.assert_array_equal(i1["state"], i2["state"])
        assert {k: v for k, v in i1.items() if k != "state"} == {
            k: v for k, v in i2.items() if k != "state"
        }


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_and_sb3_env_checkers_pass_without_warnings(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id), warn=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_registration(env_id):
    spec = gym.spec(env_id)
    steps = {"FurutaHold-v0": 1000, "FurutaNav-v0": 2000, "FurutaSwingUp-v0": 1000}
    assert spec.max_episode_steps == steps[env_id]
    env = gym.make(env_id)
    size = 7 if env_id == "FurutaSwingUp-v0" else 5
    assert env.observation_space.shape == (size,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (1,) and env.action_space.dtype == np.float32
    assert env.action_space.low[0] == -1.0 and env.action_space.high[0] == 1.0


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("options", [{}, NOISY])
def test_same_seed_same_episode_bit_for_bit(env_id, options):
    a = rollout(gym.make(env_id, **options), seed=7)
    b = rollout(gym.make(env_id, **options), seed=7)
    assert_same(a, b)
    c = rollout(gym.make(env_id, **options), seed=8)
    assert not np.array_equal(a[0][0], c[0][0]) or not np.array_equal(a[-1][0], c[-1][0])


def test_domain_randomization_draws_per_reset_within_range():
    env = gym.make("FurutaHold-v0", param_ranges={"m_w": (0.015, 0.021), "w0": (3e-3, 7e-3)})
    batch = env.unwrapped._batch
    seen = []
    for seed in range(5):
        env.reset(seed=seed)
        seen.append(batch.coef[0].copy())
    seen = np.array(seen)
    assert len({tuple(row) for row in seen}) == 5
    nominal = furuta_gym.dynamics.coefficients(furuta_gym.FurutaParams.table2(m_w=0.015))
    top = furuta_gym.dynamics.coefficients(furuta_gym.FurutaParams.table2(m_w=0.021))
    C_MGL = furuta_gym.dynamics.C_MGL
    assert np.all((seen[:, C_MGL] >= nominal[C_MGL]) & (seen[:, C_MGL] <= top[C_MGL]))


def test_pickling_round_trip_continues_the_same_episode():
    env = gym.make("FurutaNav-v0", **NOISY)
    env.reset(seed=3)
    for _ in range(10):
        env.step(np.array([0.1], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a = env.step(np.array([0.05], dtype=np.float32))
        b = clone.step(np.array([0.05], dtype=np.float32))
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[4]["state"], b[4]["state"])


def test_async_vector_env_runs_the_envs_in_subprocesses():
    envs = gym.make_vec("FurutaHold-v0", num_envs=2, vectorization_mode="async")
    try:
        obs, _ = envs.reset(seed=0)
        obs2, rewards, *_ = envs.step(np.zeros((2, 1), dtype=np.float32))
        single = gym.make("FurutaHold-v0")
        o, _ = single.reset(seed=1)
        np.testing.assert_array_equal(obs[1], o)
        assert obs2.shape == (2, 5) and rewards.shape == (2,)
    finally:
        envs.close()


@pytest.mark.parametrize(
    "action",
    [
        np.array([np.nan], dtype=np.float32),
        np.array([np.inf]),
        np.array([0.1, 0.2]),
        np.array(0.1),
        np.zeros((1, 1)),
        "0.1",
        [complex(1, 1)],
    ],
)
def test_bad_actions_raise_value_error(action):
    env = gym.make("FurutaHold-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)


def test_out_of_range_actions_are_clipped():
    results = []
    for a in (1.0, 7.5):
        env = gym.make("FurutaHold-v0")
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([a], dtype=np.float32))
        results.append(info)
    assert results[0]["torque"] == results[1]["torque"] == 0.2
    np.testing.assert_array_equal(results[0]["state"], results[1]["state"])
    env = gym.make("FurutaHold-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step([-3.0])  # plain lists are accepted
    assert info["torque"] == -0.2


def test_unknown_options_raise_type_error_listing_the_valid_ones():
    with pytest.raises(TypeError, match="torque_limit"):
        gym.make("FurutaHold-v0", torque_limt=1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"task": "cartwheel"}, "task"),
        ({"theta1_limit": 0.0}, "theta1_limit"),
        ({"theta1_limit": math.nan}, "theta1_limit"),
        ({"params": "table3"}, "params"),
        ({"control_hz": 30.0}, "whole number"),
        ({"control_hz": -1.0}, "control_hz"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"torque_noise_std": math.nan}, "torque_noise_std"),
        ({"init_tilt": 0.5}, "init_tilt"),
        ({"theta2_limit": -0.1}, "theta2_limit"),
        ({"commands": "joystick"}, "commands"),
        ({"param_ranges": {"mass": (0.0, 1.0)}}, "param_ranges"),
        ({"param_ranges": {"m_w": (0.02, 0.01)}}, "param_ranges"),
        ({"param_ranges": {"m_w": (-0.01, 0.01)}}, "m_w"),
        ({"reward_weights": {"upright": 1.0}}, "reward_weights"),
        ({"reward_weights": {"theta2": -1.0}}, "theta2"),
        ({"mdc": {"w0": -1.0}}, "w0"),
        ({"measurement_delay": 0.5}, "measurement_delay"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_invalid_option_values_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FurutaEnv(**kwargs)


def test_bad_reset_options():
    env = gym.make("FurutaHold-v0")
    with pytest.raises(ValueError, match="reset options"):
        env.reset(seed=0, options={"tilt": 0.1})
    with pytest.raises(ValueError, match="state"):
        env.reset(seed=0, options={"state": [0.0, np.nan, 0.0, 0.0]})


def test_divergence_terminates_without_passing_on_nan():
    env = gym.make("FurutaHold-v0").unwrapped
    env.reset(seed=0)
    env.nudge(1e300)  # overflows the integrator
    obs, reward, terminated, _truncated, info = env.step(np.zeros(1))
    assert terminated and info["diverged"]
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(info["state"])) and math.isfinite(reward)
    with pytest.raises(ValueError):
        env.nudge(math.nan)


def test_falling_terminates_at_the_limit_and_time_limit_truncates():
    env = gym.make("FurutaHold-v0", init_tilt=0.04)
    env.reset(seed=0)
    for k in range(1000):  # noqa: B007 (k is read after the loop)
        _, _, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
        assert not truncated
        if terminated:
            break
    assert terminated and 0.35 < abs(info["state"][2]) < 0.45 and k < 300
    env = gym.make("FurutaHold-v0", max_episode_steps=3, init_tilt=0.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(1, dtype=np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]


def test_reward_follows_the_documented_formula():
    env = gym.make("FurutaNav-v0")
    env.reset(seed=0, options={"state": [0.2, 1.5, 0.1, 0.0]})
    _, reward, _, _, info = env.step(np.array([0.4], dtype=np.float32))
    th1, dth1, th2, _ = info["state"]
    expected = (
        1
        - (th2 / 0.35) ** 2
        - 1.0 * min(1.0, (dth1 / 10) ** 2)
        - 1.0 * 0.4**2
        - 0.5 * min(1.0, ((th1 - info["target"]) / (math.pi / 2)) ** 2)
    )
    assert expected > 0
    assert info["torque"] == pytest.approx(0.4 * 0.2)
    assert reward == pytest.approx(expected, rel=1e-6)


def test_info_contents():
    env = gym.make("FurutaHold-v0")
    _, info = env.reset(seed=0)
    assert set(info) == {
        "state",
        "w",
        "pendulum_torque",
        "command",
        "target",
        "torque",
        "time",
        "diverged",
    }
    assert info["target"] is None and info["command"] == 0.0 and info["w"] == 0.0
    _, info = gym.make("FurutaNav-v0").reset(seed=0)
    assert info["target"] == 0.0
    env = gym.make("FurutaHold-v0", control_hz=50.0)
    env.reset(seed=0)
    assert env.step(np.zeros(1, dtype=np.float32))[4]["time"] == pytest.approx(0.02)


def test_set_command_needs_the_manual_source():
    env = gym.make("FurutaNav-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="manual"):
        env.set_command(1)
    env = gym.make("FurutaNav-v0", commands="manual").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.set_command(2)
    env.set_command(-1)
    assert env.step(np.zeros(1))[0][4] == -1.0


def test_rgb_array_draws_the_coil_that_is_on_and_the_pendulum_where_it_is():
    from furuta_gym.render import COIL_OFF, COIL_ON, PENDULUM

    env = gym.make("FurutaHold-v0", commands="manual", render_mode="rgb_array", init_tilt=0.0)
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.3, 0.0]})
    env.unwrapped.set_command(1)
    for _ in range(30):
        env.step(np.zeros(1, dtype=np.float32))
    frame = env.render()
    assert frame.shape == (400, 640, 3) and frame.dtype == np.uint8
    g = env.unwrapped._renderer.geometry
    right, left = g.coil_center(1), g.coil_center(-1)
    lit = frame[right[1], right[0]].astype(int)
    assert np.abs(lit - COIL_ON).max() < 30
    assert np.abs(frame[left[1], left[0]].astype(int) - COIL_OFF).max() < 5
    theta2 = env.unwrapped._batch.x[0, 2]
    x, y = g.pendulum_tip(theta2)
    px, py = g.pivot
    mid = (round(px + 0.6 * (x - px)), round(py + 0.6 * (y - py)))  # on the rod
    assert tuple(frame[mid[1], mid[0]]) == PENDULUM
    upright = (px, round(py - 0.6 * g.pendulum_length))  # where an upright rod would be
    assert tuple(frame[upright[1], upright[0]]) != PENDULUM


def test_params_names_have_one_spelling_and_the_other_is_accepted_with_a_warning():
    from furuta_gym.params import FurutaParams

    assert gym.make("FurutaHold-v0", params="paper_fit").unwrapped.config.params == (
        FurutaParams.paper_fit()
    )
    with pytest.warns(UserWarning, match="'paper-fit' is spelled 'paper_fit'"):
        env = gym.make("FurutaHold-v0", params="paper-fit")
    assert env.unwrapped.config.params == FurutaParams.paper_fit()
    with pytest.raises(ValueError, match="valid: table2, paper_fit"):
        gym.make("FurutaHold-v0", params="paperfit")


# ---------------------------------------------------------------- silent wrong semantics
@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"theta2_limit": 4.0}, "theta2_limit must be at most π"),
        ({"measurement_delay": 10**9}, "measurement_delay must be 0 to 1000"),
        ({"sensor_ranges": {"measurement_delay": (0, 10**6)}}, "within 1000 steps"),
    ],
)
def test_options_that_would_misbehave_are_rejected(options, message):
    with pytest.raises(ValueError, match=message):
        gym.make("FurutaHold-v0", **options)


@pytest.mark.parametrize(
    "action",
    [
        np.array([0.1 + 0j]),
        np.array(["0.1"]),
        np.array([True]),
        np.array([0.1], dtype=object),
        [None],
    ],
)
def test_non_real_actions_are_value_errors(action):
    env = gym.make("FurutaHold-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be real"):
        env.step(action)


def test_a_diverged_step_pays_what_a_fall_pays():
    env = gym.make("FurutaHold-v0")
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0, 1e300]})
    _, reward, terminated, _, info = env.step(np.zeros(1, np.float32))
    assert info["diverged"] and terminated and reward == 0.0
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.34, 5.0]})
    _, fall, terminated, _, info = env.step(np.zeros(1, np.float32))
    assert terminated and not info["diverged"] and fall == reward


def test_param_mixture_takes_its_value_with_its_probability_after_the_draws():
    """{"w0": (0, p)}: after the range's draw, one more uniform r; w0 = 0 when r < p, the
    range's draw otherwise (by hand from the env's generator); no mixture: the old stream."""
    from gymnasium.utils import seeding

    from furuta_gym.commands import uniform

    low, high, p = 0.0, 0.015, 0.25
    mixed = gym.make(
        "FurutaNav-v0", param_ranges={"w0": (low, high)}, param_mixture={"w0": (0.0, p)}
    )
    plain = gym.make("FurutaNav-v0", param_ranges={"w0": (low, high)})
    mgl = furuta_gym.dynamics.coefficients(furuta_gym.FurutaParams.table2())[
        furuta_gym.dynamics.C_MGL
    ]
    off = 0
    for seed in range(200):
        mixed.reset(seed=seed)
        plain.reset(seed=seed)
        rng, _ = seeding.np_random(seed)
        w0 = uniform(rng, low, high)
        expected = 0.0 if rng.random() < p else w0
        got = mixed.unwrapped.batch.mag[0, 0] / mgl  # m g l_cg w0 / (m g l_cg)
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert plain.unwrapped.batch.mag[0, 0] / mgl == pytest.approx(w0, rel=1e-12)
        off += expected == 0.0
    assert 30 <= off <= 70  # a quarter of 200, within 3.6 σ


@pytest.mark.parametrize(
    ("mixture", "match"),
    [
        ({"w0": (-1e-3, 0.2)}, "non-negative"),
        ({"w0": (0.0, 1.5)}, "probability"),
        ({"w0": (math.nan, 0.5)}, "finite"),
        ({"nope": (0.0, 0.5)}, "unknown param_mixture key"),
        ({"w0": 0.1}, "name: \\(value, probability\\)"),
    ],
)
def test_bad_param_mixture(mixture, match):
    with pytest.raises(ValueError, match=match):
        gym.make("FurutaNav-v0", param_mixture=mixture)


@pytest.mark.parametrize(
    ("ranges", "match"),
    [
        ({"nope": (0.0, 1.0)}, "unknown param_ranges key"),
        ({"w0": 0.1}, "param_ranges entries must be name: \\(low, high\\)"),
        ({"w0": (0.2, 0.1)}, "low <= high"),
        ({"w0": (-1e-3, 0.1)}, "non-negative"),
    ],
)
def test_bad_param_ranges(ranges, match):
    with pytest.raises(ValueError, match=match):
        gym.make("FurutaNav-v0", param_ranges=ranges)
