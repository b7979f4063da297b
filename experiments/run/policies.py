"""Policies by name: the classical baselines, the shipped pretrained agents
(:mod:`agents.pretrained`; a name stands for its first training seed here, for
all its seeds in ``furuta evaluate``), or a trained run's directory.

Every policy has the same interface (``predict``/``reset``, see
:mod:`baselines.controllers`) and is built for a given env, so it uses that
env's control period and torque limit: every controller, classical or
learned, sees the same observation, control rate, torque limit, noise and
seeds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from baselines.controllers import (
    Controller,
    HInfObserverController,
    HInfStateFeedback,
    LQRController,
    ZeroController,
)
from baselines.hinf_delay import HInfDelayController
from baselines.hinf_pole import HInfPoleController
from baselines.lqg import LQGController
from baselines.lqg_track import LQGTrackController
from baselines.swingup import SwingUpController
from furuta_gym.policy import Policy

__all__ = ["BASELINES", "DEFAULT_ENV", "default_env", "list_policies", "make_policy"]

#: name -> (class, description)
BASELINES: dict[str, tuple[type[Controller], str]] = {
    "hinf": (HInfObserverController, "the paper's H∞ controller with compensators, eq. (16)"),
    "hinf-ideal": (HInfStateFeedback, "the H∞ state feedback (15) on the env's velocity estimates"),
    "lqr": (LQRController, "LQR on the reduced model (10), on the velocity estimates"),
    "zero": (ZeroController, "no torque"),
    "lqg": (LQGController, "Kalman filter on the delay-augmented plant + discrete LQR (2 steps)"),
    "lqg-track": (
        LQGTrackController,
        "lqg + a planned command reference: speed profile, lean and torque from (10)",
    ),
    "hinf-pole": (HInfPoleController, "H∞ state feedback with poles in a D-stability region"),
    "hinf-delay": (
        HInfDelayController,
        "discrete H∞ state feedback (Riccati) on a Kalman filter for 2 steps of delay",
    ),
    "swingup": (
        SwingUpController,
        "FurutaSwingUp-v0: a torque energy law on the reduced energy, then lqg-catch inside "
        "|θ2| < 0.42 rad",
    ),
}


#: the env of rollout and play when no policy is a trained run
DEFAULT_ENV = "FurutaNav-v0"


def default_env(names: list[str]) -> tuple[str, str | None]:
    """The env to run ``names`` on when ``--env`` is not given: ``(env id, why)``.

    The training env of the first policy that is a trained run (its metadata's
    ``env_id``, with ``why`` naming the run), else :data:`DEFAULT_ENV` (``why`` None).
    A run whose metadata cannot be read is left for :func:`make_policy` to report.
    """
    for name in names:
        if name in BASELINES or not Path(name).is_dir():
            continue
        from agents import RunError
        from agents.rundir import read_metadata

        try:
            env_id = read_metadata(Path(name))["env_id"]
        except (RunError, KeyError, TypeError):
            continue
        import furuta_gym

        if env_id in furuta_gym.ENV_IDS:
            return env_id, f"the env {name} trained on"
    return DEFAULT_ENV, None


def make_policy(name: str, env: Any) -> Policy:
    """The policy called ``name`` (a baseline, or a trained run's directory) for ``env``.

    Raises ValueError naming the valid baselines when ``name`` is neither.
    """
    if name in BASELINES:
        return BASELINES[name][0].for_env(env)
    from agents.pretrained import shipped

    agents = shipped()
    if name in agents:
        from agents import load_policy

        return load_policy(agents[name][0], env)
    path = Path(name)
    if path.exists():
        from agents import load_policy

        return load_policy(path, env)
    raise ValueError(
        f"unknown policy {name!r}: not a baseline ({', '.join(BASELINES)}), "
        f"a shipped agent ({', '.join(agents) or 'none'}) nor an existing run"
    )


def list_policies() -> str:
    """The baselines and the shipped agents, one per line (``furuta evaluate --list-policies``)."""
    from agents.pretrained import describe, shipped

    lines = ["baselines:"]
    lines += [f"  {name:18s} {text}" for name, (_, text) in BASELINES.items()]
    agents = shipped()
    lines.append(
        "shipped pretrained agents (training seeds pooled):" if agents else "no shipped agents"
    )
    lines += [f"  {name:18s} {describe(paths)}" for name, paths in agents.items()]
    return "\n".join(lines)
