"""furuta_gym: the nonlinear Furuta pendulum of Pujol-Vazquez et al. (2018) for Gymnasium.

Importing the package registers ``FurutaHold-v0`` and ``FurutaNav-v0``.
"""

from gymnasium.envs.registration import register, registry

from furuta_gym.commands import MDCParams
from furuta_gym.config import FurutaConfig, RewardWeights
from furuta_gym.envs import FurutaEnv
from furuta_gym.params import FurutaParams

__all__ = ["ENV_IDS", "FurutaConfig", "FurutaEnv", "FurutaParams", "MDCParams", "RewardWeights"]
__version__ = "0.2.0"  # = pyproject.toml's version (tested); see CHANGELOG.md

#: Registered environment ids and their episode lengths (steps at 100 Hz).
ENV_IDS = {"FurutaHold-v0": ("hold", 1000), "FurutaNav-v0": ("nav", 2000)}

for _id, (_task, _steps) in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point="furuta_gym.envs:FurutaEnv",
            vector_entry_point="furuta_gym.vector:FurutaVectorEnv",
            max_episode_steps=_steps,
            kwargs={"task": _task},
        )
