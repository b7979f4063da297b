import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

import furuta_gym  # noqa: F401
from agents.vec_env import FurutaSB3VecEnv

N = 6


@pytest.mark.parametrize("env_id", ["FurutaHold-v0", "FurutaNav-v0"])
def test_native_vec_env_equals_dummy_vec_env_of_single_envs(env_id):
    kw = {"max_episode_steps": 70, "angle_noise_std": 1e-3}
    native = FurutaSB3VecEnv(env_id, N, seed=3, env_kwargs=kw)
    dummy = make_vec_env(env_id, n_envs=N, seed=3, env_kwargs=kw)
    np.testing.assert_array_equal(native.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    terminal = truncations = 0
    for _ in range(250):
        action = rng.uniform(-0.3, 0.3, (N, 1)).astype(np.float32)
        o1, r1, d1, i1 = native.step(action)
        o2, r2, d2, i2 = dummy.step(action)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert r1.dtype == np.float32 and d1.dtype == bool
        for a, b in zip(i1, i2, strict=True):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            np.testing.assert_array_equal(a["state"], b["state"])
            assert (a["command"], a["target"], a["w"]) == (b["command"], b["target"], b["w"])
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in a:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
                terminal += 1
                truncations += a["TimeLimit.truncated"]
            # The episode statistics of make_vec_env's Monitor, as VecMonitor reports them.
            assert ("episode" in a) == ("episode" in b)
            if "episode" in a:
                assert (a["episode"]["r"], a["episode"]["l"]) == (
                    b["episode"]["r"],
                    b["episode"]["l"],
                )
                assert a["episode"]["t"] >= 0.0
    assert terminal > N and 0 < truncations < terminal  # falls and time limits both seen


def test_info_keys_subset_and_attributes():
    env = FurutaSB3VecEnv("FurutaNav-v0", 2, info_keys=("command",), seed=0)
    env.reset()
    _, _, _, infos = env.step(np.zeros((2, 1), dtype=np.float32))
    assert set(infos[0]) == {"command", "TimeLimit.truncated"}
    assert env.get_attr("render_mode") == [None, None]
    assert env.get_attr("config")[0].task == "nav"
    assert env.env_is_wrapped(object) == [False, False]
    assert env.num_envs == 2 and env.observation_space.shape == (5,)


def test_seed_reproduces_and_bad_arguments():
    a, b = FurutaSB3VecEnv("FurutaHold-v0", 2), FurutaSB3VecEnv("FurutaHold-v0", 2)
    a.seed(5)
    b.seed(5)
    np.testing.assert_array_equal(a.reset(), b.reset())
    with pytest.raises(ValueError, match="env id"):
        FurutaSB3VecEnv("CartPole-v1", 2)
    with pytest.raises(ValueError, match="info_keys"):
        FurutaSB3VecEnv("FurutaHold-v0", 2, info_keys=("speed",))
    with pytest.raises(TypeError, match="valid options"):
        FurutaSB3VecEnv("FurutaHold-v0", 2, env_kwargs={"speed": 1})
