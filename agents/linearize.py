"""A trained agent as a linear controller at upright, for the certificate (``furuta certify``).

The network is memoryless, so near the equilibrium observation ``o* = 0`` (upright, at rest,
no command) the policy is the static gain

    ``u ≈ u* + J o``,   ``J = torque_limit · ∂a/∂o (o*)``  (N·m per rad, rad/s),

with ``a(o) = clip(π(normalize(o)), −1, 1)``: the frozen observation normalization
(:meth:`agents.policy.LoadedPolicy.normalize`, an affine map, probed exactly), the
deterministic action of the network (its mean; SAC's and TD3's tanh included), by torch
autograd, and the env's action scaling. ``u*`` is the equilibrium torque: a policy with an
offset pushes the disk even at upright. A residual run adds its base controller's own
discrete realization in parallel.

Only observation layouts this module understands are certified: the env's five entries
``[θ1, θ2, θ̇1, θ̇2, c]``, with no option of the training env that changes what the network
sees. Anything else raises :class:`LayoutError` rather than certify the wrong loop.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

__all__ = ["LayoutError", "Linearization", "linearize_policy"]

OBS_SIZE = 5

#: Probe step of the (affine) normalization, in observation units.
_PROBE = 1e-2


class LayoutError(ValueError):
    """The policy's observation layout is not one the certificate can model."""


class Linearization:
    """The result of :func:`linearize_policy`.

    Attributes
    ----------
    controller : baselines.loop.DiscreteController
        ``u = J o`` (+ the residual base's states), N·m.
    gain : ndarray, shape (5,)
        ``J`` on the whole observation [θ1, θ2, θ̇1, θ̇2, c], N·m per unit (the command's
        entry is not in the loop: the operator is outside the certificate).
    equilibrium_torque : float
        ``u*`` at the upright zero-command observation, N·m.
    saturated : bool
        The action is at its ±1 limit at ``o*`` (the true derivative is then zero).
    """

    def __init__(self, controller: Any, gain: np.ndarray, u_star: float, saturated: bool):
        self.controller = controller
        self.gain = gain
        self.equilibrium_torque = u_star
        self.saturated = saturated


def _check_layout(policy: Any) -> None:
    from furuta_gym.config import FurutaConfig

    model = getattr(policy, "model", None)
    shape = getattr(getattr(model, "observation_space", None), "shape", None)
    if shape != (OBS_SIZE,):
        raise LayoutError(
            f"{policy!r} observes a vector of shape {shape}, not the env's {OBS_SIZE} entries "
            "[θ1, θ2, θ̇1, θ̇2, c]: the certificate does not know this layout"
        )
    meta = getattr(policy, "metadata", {}) or {}
    env_kwargs = meta.get("env_kwargs") or {}
    known = {f.name for f in fields(FurutaConfig)} | {"render_mode"}
    unknown = sorted(set(env_kwargs) - known)
    if unknown:
        raise LayoutError(
            f"{policy!r} trained with env option(s) {unknown} that the certificate does not "
            "model (they may change what the network observes); refusing to certify a loop "
            "it cannot build"
        )
    if env_kwargs.get("privileged"):
        raise LayoutError(f"{policy!r} trained on privileged (true-state) observations")


def _actor(policy: Any):
    """normalized observation tensor (1, 5) -> deterministic action tensor (1, 1)."""
    sb3 = getattr(getattr(policy, "model", None), "policy", None)
    if sb3 is None or not hasattr(sb3, "_predict"):
        raise LayoutError(f"{policy!r} exposes no torch policy network to differentiate")
    return lambda t: sb3._predict(t, deterministic=True)


def linearize_policy(policy: Any, *, dt: float, torque_limit: float) -> Linearization:
    """Linearize a loaded agent (:func:`agents.load_policy`) at the upright observation.

    Parameters
    ----------
    policy : agents.policy.LoadedPolicy
        The trained policy.
    dt : float
        The env's control period, s (the controller's realization is built for it).
    torque_limit : float
        Torque at action ±1, N·m.

    Raises
    ------
    LayoutError
        For an observation layout the certificate does not model.
    """
    import torch

    from baselines.loop import DiscreteController

    _check_layout(policy)
    zero = np.zeros((1, OBS_SIZE), dtype=np.float32)
    base = np.asarray(policy.normalize(zero), dtype=np.float64)[0]
    scale = np.empty(OBS_SIZE)
    for i in range(OBS_SIZE):
        probe = zero.copy()
        probe[0, i] = _PROBE
        scale[i] = (np.asarray(policy.normalize(probe), dtype=np.float64)[0, i] - base[i]) / _PROBE
    actor = _actor(policy)
    x = torch.zeros((1, OBS_SIZE), dtype=torch.float32, requires_grad=True)
    with torch.enable_grad():
        n = torch.as_tensor(base, dtype=torch.float32)[None] + x * torch.as_tensor(
            scale, dtype=torch.float32
        )
        a = actor(n).reshape(-1)[0]
        (grad,) = torch.autograd.grad(a, x)
    a_star = float(a.detach())
    saturated = abs(a_star) >= 1.0
    gain = np.zeros(OBS_SIZE) if saturated else torque_limit * grad.numpy()[0].astype(np.float64)
    u_star = torque_limit * float(np.clip(a_star, -1.0, 1.0))
    if not math.isfinite(u_star) or not np.all(np.isfinite(gain)):
        raise ValueError(f"{policy!r}: non-finite linearization")
    name = getattr(policy, "name", "agent")
    ctrl = DiscreteController.static(gain[None, :4], dt, name)
    residual = getattr(policy, "residual", None)
    if residual is not None:
        r = residual.discrete_realization()
        if not math.isclose(r.dt, dt, rel_tol=1e-9):
            raise ValueError(f"the residual base runs at Δt = {r.dt} s, the env at {dt} s")
        ctrl = DiscreteController(r.Ac, r.Bc, r.Cc, r.Dc + ctrl.Dc, dt, name)
    return Linearization(ctrl, gain, u_star, saturated)
