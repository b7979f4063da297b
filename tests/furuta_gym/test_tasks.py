"""furuta_gym.tasks: one Task per registered env, and the envs' configs carry it."""

import gymnasium as gym
import pytest

import furuta_gym
from furuta_gym.config import FurutaConfig
from furuta_gym.tasks import ENV_IDS, HOLD, NAV, SWINGUP, TASKS


def test_every_task_has_one_env_and_the_package_exports_the_same_ids():
    assert furuta_gym.ENV_IDS is ENV_IDS
    assert [task for task, _ in ENV_IDS.values()] == list(TASKS) == [HOLD, NAV, SWINGUP]


@pytest.mark.parametrize("env_id", list(ENV_IDS))
def test_each_env_runs_its_task(env_id):
    env = gym.make(env_id)
    assert env.unwrapped.config.task == ENV_IDS[env_id][0]
    assert env.spec.max_episode_steps == ENV_IDS[env_id][1]
    env.close()


def test_an_unknown_task_is_refused_naming_the_valid_ones():
    with pytest.raises(ValueError, match="hold, nav, swingup"):
        FurutaConfig(task="balance")
