"""config_of and single_spaces: the same answers for single, wrapped and vector envs."""

import gymnasium as gym
import pytest
from gymnasium.vector import SyncVectorEnv

import furuta_gym  # noqa: F401
from furuta_gym.envinfo import config_of, single_spaces
from furuta_gym.envs import action_space, observation_space


@pytest.mark.parametrize("mode", ["single", "vector_entry_point", "sync"])
def test_config_and_spaces_of_single_and_vector_envs(mode):
    options = {"control_hz": 50.0, "torque_limit": 0.3}
    if mode == "single":
        env = gym.wrappers.RecordEpisodeStatistics(gym.make("FurutaNav-v0", **options))
    else:
        env = gym.make_vec("FurutaNav-v0", 3, vectorization_mode=mode, **options)
    config = config_of(env)
    assert (config.task, config.dt, config.torque_limit) == ("nav", 0.02, 0.3)
    assert single_spaces(env) == (observation_space(), action_space())
    env.close()


def test_what_is_not_one_furuta_config_is_refused():
    with pytest.raises(TypeError, match="not a Furuta environment"):
        config_of(gym.make("CartPole-v1"))
    with pytest.raises(TypeError, match="not a Furuta environment"):
        config_of(gym.make_vec("CartPole-v1", 2, vectorization_mode="sync"))
    mixed = SyncVectorEnv(
        [lambda: gym.make("FurutaHold-v0"), lambda: gym.make("FurutaHold-v0", torque_limit=0.3)]
    )
    with pytest.raises(ValueError, match="different configs"):
        config_of(mixed)
