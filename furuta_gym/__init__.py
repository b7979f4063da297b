"""furuta_gym: the nonlinear Furuta pendulum of Pujol-Vazquez et al. (2018) for Gymnasium.

Importing the package registers ``FurutaHold-v0``, ``FurutaNav-v0`` and ``FurutaSwingUp-v0``.
"""

from gymnasium.envs.registration import register, registry

from furuta_gym._version import __version__
from furuta_gym.commands import MDCParams
from furuta_gym.config import FurutaConfig, RewardWeights
from furuta_gym.envs import FurutaEnv, FurutaSwingUpEnv
from furuta_gym.params import FurutaParams
from furuta_gym.tasks import ENV_IDS, SWINGUP, Task

__all__ = [
    "ENV_IDS",
    "FurutaConfig",
    "FurutaEnv",
    "FurutaParams",
    "FurutaSwingUpEnv",
    "MDCParams",
    "RewardWeights",
    "Task",
    "__version__",
]

_ENTRY_POINTS = {SWINGUP: "furuta_gym.envs:FurutaSwingUpEnv"}  # its own docstring

for _id, (_task, _steps) in ENV_IDS.items():
    if _id not in registry:
        register(
            id=_id,
            entry_point=_ENTRY_POINTS.get(_task, "furuta_gym.envs:FurutaEnv"),
            vector_entry_point="furuta_gym.vector:FurutaVectorEnv",
            max_episode_steps=_steps,
            kwargs={"task": _task},
        )
