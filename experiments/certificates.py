"""The linear certificate of any policy by name, for ``furuta certify`` and ``furuta compare``.

A classical baseline gives its own discrete realization
(``Controller.discrete_realization``); a trained run is linearized at upright
(:func:`agents.linearize.linearize_policy`). Both are closed around the env's plant by
:func:`baselines.loop.certify_loop`, on the env's nominal parameters and sensor settings.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["certify_policy", "linear_controller"]


def linear_controller(policy: Any, env: Any) -> tuple[Any, float, list[str]]:
    """(DiscreteController, equilibrium torque N·m, notes) of a policy built for ``env``."""
    from baselines.controllers import control_settings

    dt, limit = control_settings(env)
    notes: list[str] = []
    if hasattr(policy, "discrete_realization"):
        ctrl = policy.discrete_realization()
        policy.reset()
        action, _ = policy.predict(np.zeros(5, dtype=np.float32))
        policy.reset()
        return ctrl, limit * float(np.asarray(action).reshape(-1)[0]), notes
    from agents.linearize import linearize_policy

    lin = linearize_policy(policy, dt=dt, torque_limit=limit)
    gain = ", ".join(f"{g:.4g}" for g in lin.gain)
    notes.append(f"learned policy linearized at upright: ∂T1/∂obs = [{gain}] N·m per unit")
    if lin.saturated:
        notes.append("the action is saturated at upright: its gain there is zero")
    return lin.controller, lin.equilibrium_torque, notes


def certify_policy(name: str, env: Any, policy: Any = None) -> Any:
    """The :class:`baselines.loop.LoopCertificate` of policy ``name`` in ``env``'s loop.

    ``policy`` is the already built policy, if the caller has it. Raises ValueError for an
    unknown policy and :class:`agents.linearize.LayoutError` for an observation layout the
    certificate cannot model.
    """
    import dataclasses

    from baselines.loop import certify_loop
    from experiments.policies import make_policy

    if policy is None:
        policy = make_policy(name, env)
    ctrl, u_star, notes = linear_controller(policy, env)
    ctrl = dataclasses.replace(ctrl, name=name)
    config = env.unwrapped.config
    cert = certify_loop(config, ctrl, equilibrium_torque=u_star)
    return dataclasses.replace(cert, notes=[*cert.notes, *notes])
