import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import furuta_gym  # noqa: F401
from furuta_gym.vector import FurutaVectorEnv

N = 4
NOISY = {
    "angle_noise_std": 1e-3,
    "torque_noise_std": 2e-3,
    "measurement_delay": 2,
    "param_ranges": {"m_w": (0.015, 0.021), "w0": (3e-3, 7e-3)},
}
# The agents' training options: per-episode sensors, θ1 masked, a history.
ROBUST = {
    **NOISY,
    "sensor_ranges": {
        "angle_noise_std": (0.0, 2e-3),
        "measurement_delay": (0, 3),
        "torque_noise_std": (0.0, 0.02),
    },
    "mask_theta1": True,
    "history": 3,
}


def actions(steps: int, seed: int = 0) -> np.ndarray:
    # Weak random torques: pendulums fall now and then, so autoreset is exercised.
    return np.random.default_rng(seed).uniform(-0.2, 0.2, size=(steps, N, 1)).astype(np.float32)


def test_make_vec_builds_the_native_vector_env():
    envs = gym.make_vec("FurutaNav-v0", num_envs=N, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, FurutaVectorEnv)
    assert envs.observation_space.shape == (N, 5) and envs.action_space.shape == (N, 1)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.unwrapped.max_episode_steps == 2000
    obs, info = envs.reset(seed=0)
    assert obs.shape == (N, 5) and obs.dtype == np.float32
    assert info["state"].shape == (N, 4) and info["_state"].all()


SWINGUP = dict(NOISY, commands="telegraph", theta1_limit=0.3)  # the cable ends some episodes


@pytest.mark.parametrize(
    ("env_id", "options"),
    [
        ("FurutaHold-v0", {}),
        ("FurutaNav-v0", NOISY),
        ("FurutaNav-v0", ROBUST),
        ("FurutaNav-v0", dict(ROBUST, command_filter=0.5)),
        ("FurutaSwingUp-v0", SWINGUP),
    ],
)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_single_envs_bit_for_bit(env_id, options, mode):
    kw = dict(options, max_episode_steps=90)
    native = gym.make_vec(
        env_id, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kw
    )
    sync = gym.make_vec(
        env_id, num_envs=N, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw
    )
    o1, _i1 = native.reset(seed=11)
    o2, _i2 = sync.reset(seed=11)
    np.testing.assert_array_equal(o1, o2)
    ended = 0
    for a in actions(300):
        r1 = native.step(a)
        r2 = sync.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(r1[4]["state"], r2[4]["state"])
        np.testing.assert_array_equal(r1[4]["w"], r2[4]["w"])
        np.testing.assert_array_equal(r1[4]["command"], r2[4]["command"])
        if mode == AutoresetMode.SAME_STEP and (r1[2] | r1[3]).any():
            done = r1[2] | r1[3]
            np.testing.assert_array_equal(r1[4]["_final_obs"], r2[4]["_final_obs"])
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
        ended += int((r1[2] | r1[3]).sum())
    assert ended >= N  # both terminations and truncations happened


def test_same_step_autoreset_returns_the_reset_observation():
    envs = FurutaVectorEnv(2, autoreset_mode="SameStep", max_episode_steps=5, init_tilt=0.0)
    envs.reset(seed=0)
    for _ in range(5):
        _obs, _, _, truncated, info = envs.step(np.zeros((2, 1)))
    assert truncated.all()
    assert info["_final_obs"].all() and info["final_info"]["time"].tolist() == [0.05, 0.05]
    assert info["time"].tolist() == [0.0, 0.0]  # already reset


def test_disabled_autoreset_needs_an_explicit_reset():
    envs = FurutaVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED, max_episode_steps=2)
    envs.reset(seed=0)
    envs.step(np.zeros((2, 1)))
    _, _, _, truncated, _ = envs.step(np.zeros((2, 1)))
    assert truncated.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.zeros((2, 1)))
    _obs, info = envs.reset(options={"reset_mask": np.array([True, False])})
    assert info["time"].tolist() == [0.0, 0.02]
    with pytest.raises(RuntimeError):
        envs.step(np.zeros((2, 1)))  # env 1 has still ended
    envs.reset(options={"reset_mask": np.array([False, True])})
    envs.step(np.zeros((2, 1)))


def test_manual_commands_and_target_masks():
    envs = FurutaVectorEnv(3, commands="manual")
    _, info = envs.reset(seed=0)
    assert not info["_target"].any() and np.isnan(info["target"]).all()
    envs.set_command([1, 0, -1])
    obs, *_ = envs.step(np.zeros((3, 1)))
    assert obs[:, 4].tolist() == [1.0, 0.0, -1.0]
    with pytest.raises(ValueError):
        envs.set_command([2, 0, 0])
    _, info = FurutaVectorEnv(2, task="nav").reset(seed=0)
    assert info["_target"].all()


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros((N,)),
        np.zeros((N + 1, 1)),
        np.full((N, 1), np.nan),
        np.zeros((N, 1), dtype=complex),
    ],
)
def test_bad_actions(bad):
    envs = FurutaVectorEnv(N)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        envs.step(bad)


def test_bad_constructor_and_reset_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        FurutaVectorEnv(0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        FurutaVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="max_episode_steps"):
        FurutaVectorEnv(2, max_episode_steps=0)
    with pytest.raises(TypeError, match="valid options"):
        FurutaVectorEnv(2, noise=1.0)
    envs = FurutaVectorEnv(2)
    with pytest.raises(ValueError, match="seeds"):
        envs.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": [1, 0]})
    with pytest.raises(ValueError, match="reset options"):
        envs.reset(options={"tilt": 0.1})


def test_seed_list_and_rgb_array_render():
    envs = FurutaVectorEnv(2, render_mode="rgb_array")
    obs, _ = envs.reset(seed=[5, 9])
    single = gym.make("FurutaHold-v0")
    np.testing.assert_array_equal(obs[1], single.reset(seed=9)[0])
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (400, 640, 3)
    envs.close()


def test_stepping_before_reset_and_bad_seeds_are_clear_errors():
    from gymnasium.error import ResetNeeded

    envs = gym.make_vec("FurutaHold-v0", 2, vectorization_mode="vector_entry_point")
    with pytest.raises(ResetNeeded, match="before calling reset"):
        envs.step(np.zeros((2, 1), np.float32))
    for seed, message in [(1.5, "takes an int"), ([-1, 2], ">= 0"), ([0], "needs 2 seeds")]:
        with pytest.raises(ValueError, match=message):
            envs.reset(seed=seed)
    envs.reset(seed=[3, None])
    envs.step(np.zeros((2, 1), np.float32))
