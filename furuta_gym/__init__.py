"""furuta_gym: the nonlinear Furuta pendulum of Pujol-Vazquez et al. (2018) for Gymnasium.

Importing the package registers ``FurutaHold-v0``, ``FurutaNav-v0`` and ``FurutaSwingUp-v0``.

What this room holds: the plant (:mod:`~furuta_gym.params`, :mod:`~furuta_gym.dynamics`,
the linear model (10) in :mod:`~furuta_gym.linear`), the magnetic commands, the sensors,
the compiled batch kernel, the single and vector envs, the episode metrics, rendering, the
run files' helpers (:mod:`~furuta_gym.runinfo`), the tasks (:mod:`~furuta_gym.tasks`) and
the :class:`~furuta_gym.policy.Policy` protocol every controller and agent satisfies.

What it may import: none of the project's other packages (it is the lowest layer;
``lint-imports`` and tests/test_imports.py check it).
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
