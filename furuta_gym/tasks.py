"""The three tasks of the Furuta envs and the registered env ids; imports nothing of the project.

A task is what an env asks of the policy: ``"hold"`` (keep the pendulum
upright, FurutaHold-v0), ``"nav"`` (keep it upright while an operator steers the
disk with the magnets, FurutaNav-v0) or ``"swingup"`` (swing it up from hanging
and keep it there, FurutaSwingUp-v0). Use the constants :data:`HOLD`,
:data:`NAV` and :data:`SWINGUP` where a string means the task (not where it names
a scenario, a baseline or a residual base that happen to share the word).
:data:`ENV_IDS` maps each registered id to its task and episode length.
"""

from __future__ import annotations

from typing import Literal

__all__ = ["ENV_IDS", "HOLD", "NAV", "SWINGUP", "TASKS", "Task"]

#: A task's name (plain strings, so configs and JSON files hold them as they are).
Task = Literal["hold", "nav", "swingup"]
HOLD: Task = "hold"
NAV: Task = "nav"
SWINGUP: Task = "swingup"
#: Every task, in the order of :data:`ENV_IDS`.
TASKS: tuple[Task, ...] = (HOLD, NAV, SWINGUP)

#: Registered environment ids: (task, episode length in steps at 100 Hz).
ENV_IDS: dict[str, tuple[Task, int]] = {
    "FurutaHold-v0": (HOLD, 1000),
    "FurutaNav-v0": (NAV, 2000),
    "FurutaSwingUp-v0": (SWINGUP, 1000),
}
