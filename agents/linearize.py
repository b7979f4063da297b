"""A trained agent as a linear controller at upright, for the certificate (``furuta certify``).

The network is memoryless, so near the equilibrium observation ``o* = 0`` (upright, at rest,
no command) the policy is the static gain

    ``u ≈ u* + J o``,   ``J = torque_limit · ∂a/∂o (o*)``  (N·m per rad, rad/s),

(with ``history``, at the steady state where the action slots hold the policy's own
upright action, the fixed point ``ā = π(0, …, 0, ā, …, ā)``),

with ``a(o) = clip(π(normalize(o)), −1, 1)``: the frozen observation normalization, the
deterministic action of the network (its mean; SAC's and TD3's tanh included) and the
action scaling, differentiated by torch autograd through
:meth:`agents.policy.LoadedPolicy.torch_module` (the very computation ``predict`` does),
times the env's torque limit. ``u*`` is the equilibrium torque: a policy with an
offset pushes the disk even at upright. A residual run adds its base controller's own
discrete realization in parallel.

Observation layouts (:mod:`furuta_gym.observation`): the env's five entries
``[θ1, θ2, θ̇1, θ̇2, c]``; with ``mask_theta1`` the network sees 0 for θ1, so its θ1 gain is
0; with ``history = k`` the network also sees the last k − 1 observations and k actions,
which become delay states of the controller (:func:`_history_controller`). Any other layout
(an unknown training option, privileged observations, a recurrent network, an observation
size that does not match the options) raises :class:`LayoutError` rather than certify the
wrong loop.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

__all__ = ["LayoutError", "Linearization", "linearize_policy"]

OBS_SIZE = 5

#: First probe step of the (affine) normalization, in observation units.
_PROBE = 1e-6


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


def _layout(policy: Any) -> tuple[bool, int]:
    """(mask_theta1, history) of the policy's observation; LayoutError if not understood."""
    from furuta_gym.config import FurutaConfig
    from furuta_gym.observation import AgentObservation, observation_options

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
    if getattr(policy, "recurrent", False):
        raise LayoutError(f"{policy!r} is recurrent: its memory is not modelled by the certificate")
    if getattr(policy, "limit_nominal", None) is not None:
        raise LayoutError(f"{policy!r} is told its torque limit (limit_observation): not modelled")
    if getattr(policy, "residual_scale", 1.0) != 1.0:
        raise LayoutError(f"{policy!r} scales its residual (residual_scale): not modelled")
    try:
        opts = observation_options(env_kwargs)
    except (TypeError, ValueError) as exc:
        raise LayoutError(f"{policy!r}: bad observation options: {exc}") from None
    if "command_filter" in opts:
        raise LayoutError(
            f"{policy!r} observes a filtered command (command_filter), whose state the "
            "certificate does not model"
        )
    try:
        size = AgentObservation(1, **opts).size
    except (TypeError, ValueError) as exc:
        raise LayoutError(f"{policy!r}: bad observation options: {exc}") from None
    model = getattr(policy, "model", None)
    shape = getattr(getattr(model, "observation_space", None), "shape", None)
    if shape != (size,):
        raise LayoutError(
            f"{policy!r} observes a vector of shape {shape}, but its options {opts} give "
            f"{size} entries: the certificate does not know this layout"
        )
    return opts["mask_theta1"], opts["history"]


def _history_controller(J: np.ndarray, k: int, dt: float, name: str) -> Any:
    """``u_t = Σ_j J_o[j] o_{t−j} + Σ_j J_a[j] u_{t−1−j}`` as a DiscreteController.

    ``J`` is the gain on the agent's observation (:mod:`furuta_gym.observation`'s layout,
    torque units on the observation slots, dimensionless on the action slots: an action
    slot holds ``u/torque_limit`` and the output is ``torque_limit·a``). States:
    ``[o_{t−1}, …, o_{t−k+1}]`` (4 each: the command is not in the loop) and
    ``[u_{t−1}, …, u_{t−k}]``.
    """
    from baselines.loop import DiscreteController

    Jo = [J[OBS_SIZE * j : OBS_SIZE * j + 4] for j in range(k)]
    Ja = J[OBS_SIZE * k :]
    no, nu = 4 * (k - 1), k
    n = no + nu
    A, B = np.zeros((n, n)), np.zeros((n, 4))
    Cc = np.concatenate([*Jo[1:], Ja])[None, :]
    Dc = Jo[0][None, :]
    if k > 1:
        B[:4] = np.eye(4)  # o_{t-1} <- o_t
        for j in range(1, k - 1):
            A[4 * j : 4 * j + 4, 4 * (j - 1) : 4 * j] = np.eye(4)
    A[no] = Cc[0]  # u_{t-1} <- u_t
    B[no] = Dc[0]
    for j in range(1, k):
        A[no + j, no + j - 1] = 1.0
    return DiscreteController(A, B, Cc, Dc, dt, name)


def _module(policy: Any) -> Any:
    """The policy's torch module (normalization, network, action scaling), if it has one."""
    make = getattr(policy, "torch_module", None)
    if make is None:
        return None
    try:
        return make(network_only=True)
    except (AttributeError, TypeError):
        return None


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

    mask_theta1, history = _layout(policy)
    k = max(history, 1)
    size = OBS_SIZE * k + history
    module = _module(policy)
    if module is not None:  # agent observation -> action, all in torch (agents.policy)
        point = torch.zeros((1, size), dtype=torch.float32)
        if history:
            # At upright the action slots hold the policy's own steady action ā, the fixed
            # point of ā = π(0, …, 0, ā, …, ā): linearize there, not at zero actions.
            with torch.no_grad():
                for _ in range(500):
                    a_bar = float(module(point).reshape(-1)[0])
                    done = abs(a_bar - float(point[0, OBS_SIZE * k])) < 1e-9
                    point[0, OBS_SIZE * k :] = a_bar
                    if done:
                        break
        x = point.clone().requires_grad_(True)
        with torch.enable_grad():
            a = module(x).reshape(-1)[0]
            (grad,) = torch.autograd.grad(a, x)
    else:  # an older policy object: probe its (affine) normalization, then the network
        zero = np.zeros((1, size), dtype=np.float32)
        base = np.asarray(policy.normalize(zero), dtype=np.float64)[0]
        scale = np.array([_slope(policy, zero, base, i, _PROBE) for i in range(size)])
        steps = np.where(np.abs(scale) > 0, 0.5 / np.maximum(np.abs(scale), 1e-300), _PROBE)
        scale = np.array([_slope(policy, zero, base, i, float(steps[i])) for i in range(size)])
        actor = _actor(policy)
        x = torch.zeros((1, size), dtype=torch.float32, requires_grad=True)
        with torch.enable_grad():
            n = torch.as_tensor(base, dtype=torch.float32)[None] + x * torch.as_tensor(
                scale, dtype=torch.float32
            )
            a = torch.clamp(actor(n).reshape(-1)[0], -1.0, 1.0)
            (grad,) = torch.autograd.grad(a, x)
    a_star = float(a.detach())
    saturated = abs(a_star) >= 1.0
    J = np.zeros(size) if saturated else grad.numpy()[0].astype(np.float64)
    if mask_theta1:  # the network is shown 0 in place of θ1
        J[0 : OBS_SIZE * k : OBS_SIZE] = 0.0
    J[: OBS_SIZE * k] *= torque_limit  # observation slots: N·m per unit
    u_star = torque_limit * float(np.clip(a_star, -1.0, 1.0))
    if not math.isfinite(u_star) or not np.all(np.isfinite(J)):
        raise ValueError(f"{policy!r}: non-finite linearization")
    name = getattr(policy, "name", "agent")
    gain = J[:OBS_SIZE]
    if history:
        ctrl = _history_controller(J, history, dt, name)
    else:
        ctrl = DiscreteController.static(gain[None, :4], dt, name)
    residual = getattr(policy, "residual", None)
    if residual is not None:
        r = residual.discrete_realization()
        if not math.isclose(r.dt, dt, rel_tol=1e-9):
            raise ValueError(f"the residual base runs at Δt = {r.dt} s, the env at {dt} s")
        ctrl = _parallel(ctrl, r, name, getattr(residual, "torque_input", None))
    return Linearization(ctrl, gain, u_star, saturated)


def _slope(policy: Any, zero: np.ndarray, base: np.ndarray, i: int, h: float) -> float:
    """∂ normalize(o)_i / ∂ o_i at 0, by one step of ``h`` (the normalization is affine)."""
    probe = zero.copy()
    probe[0, i] = h
    h = float(probe[0, i])  # as float32 represents it
    return (float(np.asarray(policy.normalize(probe), dtype=np.float64)[0, i]) - base[i]) / h


def _parallel(a: Any, b: Any, name: str, feed: np.ndarray | None = None) -> Any:
    """The sum of two controllers' torques on the same observation.

    ``feed`` (nb, 1): the base ``b``'s filter is also fed ``a``'s torque, ``ξ_b⁺ = Ac_b ξ_b +
    Bc_b o + feed · u_a`` (:class:`agents.residual.FilteredBase`: lqg's Kalman prediction
    sees the torque applied, the residual's included).
    """
    from scipy.linalg import block_diag

    from baselines.loop import DiscreteController

    Ac = block_diag(a.Ac, b.Ac)
    Bb = b.Bc
    if feed is not None:
        Ac[a.Ac.shape[0] :, : a.Ac.shape[0]] = feed @ a.Cc
        Bb = b.Bc + feed @ a.Dc
    return DiscreteController(
        Ac,
        np.vstack([a.Bc, Bb]),
        np.hstack([a.Cc, b.Cc]),
        a.Dc + b.Dc,
        a.dt,
        name,
    )
