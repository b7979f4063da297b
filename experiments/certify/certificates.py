"""The linear certificate of any policy by name, for ``furuta certify`` and ``furuta compare``.

A classical baseline gives its own discrete realization
(``Controller.discrete_realization``); a trained run is linearized at upright
(:func:`agents.linearize.linearize_policy`). Both are closed around the env's plant by
:func:`baselines.loop.certify_loop`, on the env's nominal parameters and sensor settings.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from furuta_gym.policy import Policy

__all__ = ["certify_policy", "certify_specs", "linear_controller"]


def linear_controller(policy: Policy, env: Any) -> tuple[Any, float, list[str]]:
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


def certify_policy(name: str, env: Any, policy: Policy | None = None) -> Any:
    """The :class:`baselines.loop.LoopCertificate` of policy ``name`` in ``env``'s loop.

    ``policy`` is the already built policy, if the caller has it. Raises ValueError for an
    unknown policy and :class:`agents.linearize.LayoutError` for an observation layout the
    certificate cannot model.
    """
    import dataclasses

    from baselines.loop import certify_loop
    from experiments.run.policies import make_policy

    if policy is None:
        policy = make_policy(name, env)
    ctrl, u_star, notes = linear_controller(policy, env)
    ctrl = dataclasses.replace(ctrl, name=name)
    config = env.unwrapped.config
    cert = certify_loop(config, ctrl, equilibrium_torque=u_star)
    extra: dict[str, Any] = {}
    if hasattr(policy, "command_path") and cert.stable:
        from baselines.loop import command_response

        extra["command_response"] = command_response(config, policy.command_path()).as_dict()
        notes.append("command_response: the loop from a held command c = 1 to the disk velocity")
    return dataclasses.replace(cert, notes=[*cert.notes, *notes], **extra)


def certify_specs(
    specs: Any,
    *,
    env_id: str = "FurutaHold-v0",
    roa_n: int = 11,
    progress: bool = True,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The certificate and the sampled ROA of every source of every policy spec.

    Returns ``(records, roa_maps)``: one record per source (label ``policy`` or
    ``policy (run)`` for the seeds of an agent), with the certificate's figures and
    ``roa_fraction``; ``roa_maps`` maps the same labels to
    :class:`experiments.certify.roa.ROAResult`. A source that cannot be certified (an observation
    layout the certificate does not model) gets ``error`` instead. ``roa_n = 0`` skips the
    ROA.
    """
    import functools
    from pathlib import Path

    import gymnasium as gym
    from tqdm.auto import tqdm

    import furuta_gym
    from agents.linearize import LayoutError
    from experiments.certify.roa import region_of_attraction
    from experiments.run.policies import make_policy

    pairs = [(spec, src) for spec in specs for src in spec.sources]
    records: list[dict[str, Any]] = []
    maps: dict[str, Any] = {}
    task = furuta_gym.ENV_IDS[env_id][0]
    env = gym.make(env_id)
    try:
        for spec, src in tqdm(pairs, desc="certify", unit="policy", disable=not progress):
            label = spec.label if len(spec.sources) == 1 else f"{spec.label} ({Path(src).name})"
            rec: dict[str, Any] = {"policy": spec.label, "label": label, "source": src}
            try:
                cert = certify_policy(src, env)
            except LayoutError as exc:
                rec["error"] = str(exc)
                records.append(rec)
                continue
            d = cert.as_dict()
            keys: tuple[str, ...] = ("stable", "spectral_radius", "hinf_norm", "gain_margin_db")
            keys += ("phase_margin_deg", "disk_margin", "delay_margin_steps", "delay_margin_s")
            keys += ("equilibrium_torque", "spectral_radius_by_delay")
            rec.update({k: d[k] for k in keys})
            if roa_n:
                roa = region_of_attraction(
                    functools.partial(make_policy, src), env_options={"task": task}, n=roa_n
                )
                maps[label] = roa
                rec["roa_fraction"] = roa.fraction
            records.append(rec)
    finally:
        env.close()
    return records, maps
