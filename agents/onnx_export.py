"""Export a policy, learned or classical, with all its memory, as one ONNX graph.

:func:`export_onnx` writes a policy (an :class:`agents.policy.LoadedPolicy` or a
controller of :mod:`baselines`) as an ONNX model that onnxruntime runs without
this project, Stable-Baselines3 or torch (``furuta export-policy SOURCE --onnx FILE``).

Graph
-----
Inputs: ``observation``, float32 (N, n_obs), the env's raw observation
(:data:`OBSERVATION_LAYOUT`); for a policy with memory, ``state``, float64
(N, n_state). Outputs: ``action``, float32 (N, 1), the env's normalized torque
``T1 / torque_limit`` in [-1, 1]; for a policy with memory, ``next_state``,
float64 (N, n_state), to feed back at the next step. An all-zeros state means
"just reset": the graph then does what ``predict`` does on the first call after
``reset()`` (history filled with the first observation, compensators started at
rest). A memoryless policy (``lqr``, ``hinf-pole``, ``hinf-ideal``, ``zero``, an
agent without history on a memoryless base) has neither ``state`` nor
``next_state``.

Everything ``predict`` does is inside the graph, in its order and precision:

1. the agent's observation (:class:`furuta_gym.observation.AgentObservation`):
   θ1 masking and the history of observations and of the policy's own last
   actions (kept in ``state``);
2. the frozen VecNormalize statistics, in float64, as ``VecNormalize`` does;
3. the network's deterministic action and SB3's action scaling or clipping
   (:class:`agents.policy_format.ActorModule`); for RecurrentPPO (``ppo_lstm``),
   the actor's LSTM, its hidden and cell states kept in ``state`` (zeroed at a
   start, as ``episode_start`` does);
4. for a residual run, the base controller's action on the raw observation
   (float64, with its memory in ``state``), added and clipped to [-1, 1].

The classical controllers are rebuilt from their matrices: the state feedback
(15) (``hinf-ideal``, ``lqr``, ``hinf-pole``), the compensators of (16)
(``hinf``, two states), any discrete state-space controller
(:class:`baselines.controllers.StateSpaceController`: ``lqg``'s Kalman filter
and LQR, ``hinf-delay``; ``lqg-track`` with its command path), and ``swingup``'s
energy pumping with its hysteresis switch to the catch controller, exported as graph
logic (states: catching or not, the held energy and the catch's own; ``swingup-v1``:
catching or not). The env's velocity filter is part of the env, not of any policy: the
observation already holds its estimates. A residual on ``lqg`` or ``lqg-track``
(:class:`agents.residual.FilteredBase`, whose filter is fed the action applied) is
refused with :class:`ExportError`.

The state's layout is written into the model's metadata (``state_layout``),
with the env id and options it expects, the observation layout, the control
period and torque limit, the source and its SHA-256 and the package version
(:func:`read_metadata` reads them back).
"""

from __future__ import annotations

import io
import json
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from furuta_gym.runinfo import atomic_write

__all__ = [
    "FORMAT",
    "OBSERVATION_LAYOUT",
    "ExportError",
    "PolicyGraph",
    "export_onnx",
    "policy_graph",
    "read_metadata",
]

#: the ``format`` metadata entry of an exported policy
FORMAT = "furuta-gym/onnx-policy/1"
#: the env's raw observation columns (FurutaSwingUp-v0 has all 7, the others the first 5)
OBSERVATION_LAYOUT = (
    "theta1 (rad)",
    "theta2 (rad)",
    "theta1_dot estimate (rad/s)",
    "theta2_dot estimate (rad/s)",
    "command",
    "sin theta2",
    "cos theta2",
)
OPSET = 17


class ExportError(ValueError):
    """A policy whose structure the ONNX export does not cover (one-line message)."""


# --------------------------------------------------------------------------- base controllers
def _f64(value: Any) -> torch.Tensor:
    return torch.tensor(np.array(value, dtype=np.float64), dtype=torch.float64)


class _Controller(torch.nn.Module):
    """A baseline controller in float64: (obs (N, ≥4), memory (N, size), started (N, 1))
    -> (torque T1 N·m (N,), next memory (N, size))."""

    size = 0
    labels: tuple[str, ...] = ()

    def forward(
        self, obs: torch.Tensor, memory: torch.Tensor, started: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        raise NotImplementedError


class _Zero(_Controller):
    def forward(self, obs, memory, started):
        return obs[:, 0] * 0.0, memory


class _Feedback(_Controller):
    """(15): ``u = K1 θ̇1 + K2 θ2 + K3 θ̇2`` on the observation (memoryless)."""

    def __init__(self, K: np.ndarray) -> None:
        super().__init__()
        self.register_buffer("K", _f64(K))

    def forward(self, obs, memory, started):
        K = self.K
        return K[0] * obs[:, 2] + K[1] * obs[:, 1] + K[2] * obs[:, 3], memory


class _Observer(_Controller):
    """(16): compensators ``p_{k+1} = e^{aΔt} p + (e^{aΔt} − 1)/a · b θ`` started at
    ``p = −(b/a) θ``, ``u = s (K1 ṗ1 + K2 θ2 + K3 ṗ2)``."""

    size = 2
    labels = ("compensator p1 (rad)", "compensator p2 (rad)")

    def __init__(self, controller: Any) -> None:
        super().__init__()
        self.register_buffer("K", _f64(controller.K))
        self.scale, self.a, self.b = controller.scale, controller.a, controller.b
        self.phi, self.gamma = controller._phi, controller._gamma

    def forward(self, obs, memory, started):
        theta = obs[:, :2]
        p = torch.where(started, memory, -(self.b / self.a) * theta)
        p_dot = self.a * p + self.b * theta
        K = self.K
        torque = self.scale * (K[0] * p_dot[:, 0] + K[1] * theta[:, 1] + K[2] * p_dot[:, 1])
        return torque, self.phi * p + self.gamma * theta


class _StateSpace(_Controller):
    """``u = Cc ξ + Dc o``, ``ξ⁺ = Ac ξ + Bc o`` on ``o = obs[:4]``, started at rest."""

    def __init__(self, controller: Any) -> None:
        super().__init__()
        r = controller.realization
        self.size = r.order
        self.labels = tuple(f"{controller.name} xi{i}" for i in range(r.order))
        for name, value in (
            ("Ac", r.Ac),
            ("Bc", r.Bc),
            ("Cc", r.Cc),
            ("Dc", r.Dc),
            ("rest", controller._rest),
        ):
            self.register_buffer(name, _f64(value))

    def forward(self, obs, memory, started):
        o = obs[:, :4]
        xi = torch.where(started, memory, o @ self.rest.T)
        u = xi @ self.Cc.T + o @ self.Dc.T
        return u[:, 0], xi @ self.Ac.T + o @ self.Bc.T


class _CommandStateSpace(_Controller):
    """``lqg-track``: ``u = Cc z + Dc o + Dcmd c``, ``z⁺ = Ac z + Bc o + Bcmd c`` with ``z =
    [ξ, g]`` (:meth:`baselines.lqg_track.LQGTrackController.command_path`), the command ``c =
    clip(obs[4], −1, 1)``; started with ξ at rest for the first reading and the reference
    generator g at rest (zeros)."""

    def __init__(self, controller: Any) -> None:
        super().__init__()
        path = controller.command_path()
        r = path.controller
        self.size = r.order
        nc = self.nc = controller.realization.order
        self.labels = (
            *(f"{controller.name} xi{i}" for i in range(nc)),
            *(f"{controller.name} reference g{i}" for i in range(self.size - nc)),
        )
        for name, value in (
            ("Ac", r.Ac),
            ("Bc", r.Bc),
            ("Cc", r.Cc),
            ("Dc", r.Dc),
            ("Bcmd", path.Bcmd),
            ("Dcmd", path.Dcmd),
            ("rest", controller._rest),
        ):
            self.register_buffer(name, _f64(value))

    def forward(self, obs, memory, started):
        o = obs[:, :4]
        c = torch.clamp(obs[:, 4:5], -1.0, 1.0)
        rest = torch.cat([o @ self.rest.T, torch.zeros_like(memory[:, self.nc :])], dim=1)
        z = torch.where(started, memory, rest)
        u = z @ self.Cc.T + o @ self.Dc.T + c @ self.Dcmd.T
        return u[:, 0], z @ self.Ac.T + o @ self.Bc.T + c @ self.Bcmd.T


class _SwingUpV1(_Controller):
    """``swingup-v1`` (:class:`baselines.swingup.SwingUpV1Controller`): PFL energy pumping
    (energy target 0, the pump clipped by the torque limit only) and the hysteresis switch
    to a memoryless catch controller; the memory is ``catching`` (0 or 1)."""

    size = 1
    labels = ("swingup catching (0 or 1)",)

    def __init__(self, controller: Any) -> None:
        super().__init__()
        from furuta_gym.dynamics import C_C1, C_H, C_J1BAR, C_JXBAR, C_JY, C_JZBAR, C_MGL

        c = controller._coef
        self.mgl, self.h, self.jz = float(c[C_MGL]), float(c[C_H]), float(c[C_JZBAR])
        self.jx, self.jy, self.j1, self.c1 = (
            float(c[C_JXBAR]),
            float(c[C_JY]),
            float(c[C_J1BAR]),
            float(c[C_C1]),
        )
        self.v_max, self.k_energy = controller.v_max, controller.k_energy
        self.k_p, self.k_d = controller.k_p, controller.k_d
        self.catch_angle, self.release_angle = controller.catch_angle, controller.release_angle
        self.catch = _controller(controller.catch)
        if self.catch.size:
            raise ExportError(f"swingup's catch controller {controller.catch.name} has a memory")

    def pump(self, obs: torch.Tensor) -> torch.Tensor:
        th1, th2, w1, w2 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
        mgl, h, jz = self.mgl, self.h, self.jz
        s, co = torch.sin(th2), torch.cos(th2)
        energy = 0.5 * jz * w2 * w2 + mgl * (co - 1.0)
        direction = torch.where(-w2 * co >= 0.0, 1.0, -1.0).to(torch.float64)
        error = torch.clamp(self.k_energy * (0.0 - energy) / mgl, -1.0, 1.0)
        v = self.v_max * error * direction
        v = v - (self.k_p * th1 + self.k_d * w1)
        dj = self.jx - self.jy
        m11 = self.j1 + self.jx * s * s + self.jy * co * co
        m12 = h * co
        f2 = dj * s * co * w1 * w1 + mgl * s
        f1 = m11 * v + m12 * (f2 - m12 * v) / jz
        return f1 + self.c1 * w1 + 2.0 * dj * s * co * w1 * w2 - h * s * w2 * w2

    def forward(self, obs, memory, started):
        angle = torch.abs(obs[:, 1])
        before = torch.logical_and(started[:, 0], memory[:, 0] > 0.5)
        held = (angle <= self.release_angle).to(torch.float64)  # (onnxruntime has no Where
        near = (angle < self.catch_angle).to(torch.float64)  # on booleans: 0/1 floats)
        catching = torch.where(before, held, near)
        caught, _ = self.catch(obs, memory[:, :0], started)
        torque = torch.where(catching > 0.5, caught, self.pump(obs))
        return torque, catching[:, None]


class _SwingUp(_Controller):
    """``swingup`` (:class:`baselines.swingup.SwingUpController`): the torque energy law on
    the reduced energy, read where cos θ2 > ``hold_cos`` and held below, and the hysteresis
    switch to the catch controller, whose state (``lqg``'s) is initialized at the switch
    from the measurements; the memory is ``catching`` (0 or 1), the held energy (per
    m g l_cg) and the catch's state."""

    def __init__(self, controller: Any) -> None:
        super().__init__()
        from furuta_gym.dynamics import C_H, C_J1BAR, C_JXBAR, C_JY, C_JZBAR, C_MGL

        c = controller._coef
        self.mgl, self.h, self.jz = float(c[C_MGL]), float(c[C_H]), float(c[C_JZBAR])
        self.jx, self.jy, self.j1 = float(c[C_JXBAR]), float(c[C_JY]), float(c[C_J1BAR])
        self.amplitude, self.limit = controller.pump_amplitude, controller.torque_limit
        self.k_energy, self.energy_target = controller.k_energy, controller.energy_target
        self.k_p, self.k_d, self.hold_cos = controller.k_p, controller.k_d, controller.hold_cos
        self.catch_angle, self.release_angle = controller.catch_angle, controller.release_angle
        r = controller._ss
        self.order = 0 if r is None else r.order
        if r is None:
            self.catch = _controller(controller.catch)
            if self.catch.size:
                raise ExportError(
                    f"swingup's catch controller {controller.catch.name} has a memory"
                )
        else:
            for name, value in (
                ("Ac", r.Ac),
                ("Bc", r.Bc),
                ("Cc", r.Cc),
                ("Dc", r.Dc),
                ("init", controller._init),
            ):
                self.register_buffer(name, _f64(value))
        self.size = 2 + self.order
        self.labels = (
            "swingup catching (0 or 1)",
            "swingup held reduced energy (per m g l_cg)",
            *(f"swingup catch {controller.catch.name} xi{i}" for i in range(self.order)),
        )

    def energy(self, th2: torch.Tensor, w2: torch.Tensor) -> torch.Tensor:
        s, co = torch.sin(th2), torch.cos(th2)
        m11 = self.j1 + self.jx * s * s + self.jy * co * co
        inertia = self.jz - (self.h * co) ** 2 / m11
        return 0.5 * inertia * w2 * w2 / self.mgl + co - 1.0

    def forward(self, obs, memory, started):
        th1, th2, w1, w2 = obs[:, 0], obs[:, 1], obs[:, 2], obs[:, 3]
        angle, co = torch.abs(th2), torch.cos(th2)
        before = torch.logical_and(started[:, 0], memory[:, 0] > 0.5)
        held = (angle <= self.release_angle).to(torch.float64)  # (onnxruntime has no Where
        near = (angle < self.catch_angle).to(torch.float64)  # on booleans: 0/1 floats)
        catching = torch.where(before, held, near)
        live = self.energy(th2, w2)
        energy = torch.where(started[:, 0], memory[:, 1], live)
        energy = torch.where(co > self.hold_cos, live, energy)
        direction = torch.where(-w2 * co >= 0.0, 1.0, -1.0).to(torch.float64)
        gain = torch.clamp(self.k_energy * (self.energy_target - energy), -1.0, 1.0)
        pump = self.amplitude * gain * direction - (self.k_p * th1 + self.k_d * w1)
        pump = torch.clamp(pump, -self.limit, self.limit)
        if self.order == 0:
            caught, _ = self.catch(obs, memory[:, :0], started)
            xi_next = memory[:, 2:]
        else:
            o = obs[:, :4]
            entering = torch.logical_and(catching > 0.5, torch.logical_not(before))
            xi = torch.where(entering[:, None], o @ self.init.T, memory[:, 2:])
            caught = (xi @ self.Cc.T + o @ self.Dc.T)[:, 0]
            xi_next = torch.where(catching[:, None] > 0.5, xi @ self.Ac.T + o @ self.Bc.T, xi)
        torque = torch.where(catching > 0.5, caught, pump)
        return torque, torch.cat([catching[:, None], energy[:, None], xi_next], dim=1)


def _controller(controller: Any) -> _Controller:
    """The torch form of a :mod:`baselines` controller, or ExportError naming why not."""
    from baselines.controllers import (
        HInfObserverController,
        HInfStateFeedback,
        StateSpaceController,
        ZeroController,
    )
    from baselines.lqg_track import LQGTrackController
    from baselines.swingup import SwingUpController, SwingUpV1Controller

    if isinstance(controller, LQGTrackController):  # before its base class: the command path
        return _CommandStateSpace(controller)
    if isinstance(controller, SwingUpController):
        return _SwingUp(controller)
    if isinstance(controller, SwingUpV1Controller):
        return _SwingUpV1(controller)
    if isinstance(controller, HInfObserverController):
        return _Observer(controller)
    if isinstance(controller, StateSpaceController):
        return _StateSpace(controller)
    if isinstance(controller, HInfStateFeedback):
        return _Feedback(controller.K)
    if isinstance(controller, ZeroController):
        return _Zero()
    raise ExportError(
        f"cannot export controller {getattr(controller, 'name', type(controller).__name__)!r} "
        f"({type(controller).__name__}): the ONNX export knows the state feedback, the "
        "compensators of (16), discrete state-space controllers and swingup"
    )


# --------------------------------------------------------------------------- the graph
def _recurrent_actor(policy: Any, normalization: Any) -> torch.nn.Module:
    """RecurrentPPO's actor as a step with memory (the LSTM's hidden and cell states)."""
    from agents.policy_format import ActorModule

    class RecurrentActor(ActorModule):
        """(agent observation, memory (N, 2·layers·hidden), started) -> (action, next memory):
        normalization -> features -> the actor's LSTM (states zeroed at a start, as
        ``episode_start`` does) -> MLP -> deterministic action -> scaling."""

        def __init__(self) -> None:
            super().__init__(policy, normalization)
            lstm = policy.lstm_actor
            self.layers, self.hidden = int(lstm.num_layers), int(lstm.hidden_size)
            self.size = 2 * self.layers * self.hidden
            self.labels = tuple(
                f"lstm {part}[{layer}][{j}]"
                for part in ("h", "c")
                for layer in range(self.layers)
                for j in range(self.hidden)
            )

        def step(
            self, obs: torch.Tensor, memory: torch.Tensor, started: torch.Tensor
        ) -> tuple[torch.Tensor, torch.Tensor]:
            p, half = self.policy, self.layers * self.hidden
            keep = started.float()

            def unpack(block: torch.Tensor) -> torch.Tensor:
                x = (block.float() * keep).reshape(-1, self.layers, self.hidden)
                return x.transpose(0, 1).contiguous()

            h, c = unpack(memory[:, :half]), unpack(memory[:, half:])
            features = p.pi_features_extractor(self.normalized(obs))
            out, (h, c) = p.lstm_actor(features.unsqueeze(0), (h, c))
            latent = p.mlp_extractor.forward_actor(out[0])
            action = p._get_action_dist_from_latent(latent).get_actions(deterministic=True)

            def pack(x: torch.Tensor) -> torch.Tensor:
                return x.transpose(0, 1).reshape(-1, half)

            return self.scaled(action), torch.cat([pack(h), pack(c)], dim=1).double()

    return RecurrentActor()


class PolicyGraph(torch.nn.Module):
    """One step of a policy: (observation, state) -> (action, next state), all in torch.

    Built by :func:`policy_graph`. ``state`` is float64 (N, :attr:`state_size`),
    laid out as :attr:`state_layout`; with ``state_size == 0`` the policy is
    memoryless and ``forward`` takes and returns an empty state.
    """

    # An ActorModule (``network(x)``), or a recurrent actor (``step``, ``labels``, ``size``).
    network: Any

    def __init__(
        self,
        *,
        raw_size: int,
        torque_limit: float,
        network: torch.nn.Module | None = None,
        observation: Mapping[str, Any] | None = None,
        base: _Controller | None = None,
    ) -> None:
        super().__init__()
        self.raw_size = int(raw_size)
        self.torque_limit = float(torque_limit)
        self.network = network
        opts = observation or {"mask_theta1": False, "history": 0}
        self.mask_theta1 = bool(opts["mask_theta1"]) and network is not None
        self.history = int(opts["history"]) if network is not None else 0
        self.base = base
        self.n_obs = self.raw_size * max(self.history, 1)
        self.agent_size = self.n_obs + self.history  # the agent's observation
        base_size = base.size if base is not None else 0
        self.lstm_size = int(getattr(network, "size", 0))
        layout: list[str] = []
        if self.history:
            layout += [f"agent observation {i}" for i in range(self.agent_size)]
            layout.append("last action")
        if self.lstm_size:
            assert network is not None
            layout += list(self.network.labels)
        if base is not None:
            layout += list(base.labels)
        self.memory = bool(layout)
        if self.memory:
            layout.insert(0, "started (0: just reset, 1: running)")
        self.state_layout = tuple(layout)
        self.state_size = len(layout)
        self._base_at = self.state_size - base_size
        self._lstm_at = self._base_at - self.lstm_size

    def forward(
        self, observation: torch.Tensor, state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Action (N, 1) float32 and the next state (N, state_size) float64."""
        obs = observation.float()
        started = state[:, :1] > 0.5 if self.memory else None
        parts: list[torch.Tensor] = []
        action = None
        seen = None
        next_lstm = state[:, :0]
        if self.network is not None:
            seen = self._agent_observation(obs, state, started)
            if self.lstm_size:
                assert started is not None
                lstm = state[:, self._lstm_at : self._base_at]
                action, next_lstm = self.network.step(seen, lstm, started)
            else:
                action = self.network(seen).float()
        if self.base is not None:
            mem = state[:, self._base_at :]
            if started is None:
                started = torch.zeros_like(obs[:, :1], dtype=torch.bool)
            torque, next_mem = self.base(obs.double(), mem, started)
            base = torch.clamp(torque / self.torque_limit, -1.0, 1.0).float()[:, None]
            action = base if action is None else torch.clamp(action + base, -1.0, 1.0)
        else:
            next_mem = state[:, :0]
        assert action is not None
        if self.memory:
            parts.append(torch.ones_like(state[:, :1]))
            if self.history:
                assert seen is not None
                parts += [seen.double(), torch.clamp(action, -1.0, 1.0).double()]
            parts += [next_lstm, next_mem]
            return action, torch.cat(parts, dim=1)
        return action, state

    def _agent_observation(
        self, obs: torch.Tensor, state: torch.Tensor, started: torch.Tensor | None
    ) -> torch.Tensor:
        """:class:`furuta_gym.observation.AgentObservation`'s reset and push, in float32."""
        if self.mask_theta1:
            obs = torch.cat([torch.zeros_like(obs[:, :1]), obs[:, 1:]], dim=1)
        if not self.history:
            return obs
        k, n, size = self.history, self.n_obs, self.raw_size
        fresh = torch.cat([obs] * k + [torch.zeros_like(obs[:, :1])] * k, dim=1)
        old = state[:, 1 : 1 + self.agent_size].float()
        last = torch.clamp(state[:, 1 + self.agent_size : 2 + self.agent_size].float(), -1.0, 1.0)
        pushed = [obs]
        if k > 1:
            pushed.append(old[:, : n - size])
        pushed.append(last)
        if k > 1:
            pushed.append(old[:, n : n + k - 1])
        assert started is not None  # a history is a memory
        return torch.where(started, torch.cat(pushed, dim=1), fresh)


def policy_graph(policy: Any) -> PolicyGraph:
    """The :class:`PolicyGraph` of a loaded agent or a baseline controller.

    Raises
    ------
    ExportError
        For a controller the export does not cover.
    """
    from agents.policy import LoadedPolicy

    if isinstance(policy, LoadedPolicy):
        if policy.limit_nominal is not None or policy.residual_scale != 1.0:
            raise ExportError(
                f"cannot export {policy.name}: limit_observation and residual_scale are not in "
                "the ONNX graph; evaluate it with furuta evaluate instead"
            )
        if policy.recurrent:
            network = _recurrent_actor(_sb3_policy(policy), policy.normalizer)
        else:
            network = policy.model.torch_module()
        from agents.residual import FilteredBase

        if "command_filter" in policy.observation_options:
            raise ExportError(
                "cannot export an agent that observes a filtered command (command_filter): "
                "the ONNX graph does not model the filter's state; evaluate it with furuta "
                "evaluate instead"
            )
        if isinstance(policy.residual, FilteredBase):
            raise ExportError(
                f"cannot export a residual on {policy.residual.name}: its Kalman filter is fed "
                "the action applied (policy included), which the ONNX graph does not model; "
                "evaluate it with furuta evaluate instead"
            )
        base = None if policy.residual is None else _controller(policy.residual)
        limit = float((policy.metadata.get("control") or {}).get("torque_limit", 0.2))
        if policy.residual is not None:
            limit = policy.residual.torque_limit
        graph = PolicyGraph(
            raw_size=policy.raw_size,
            torque_limit=limit,
            network=network,
            observation=policy.observation_options,
            base=base,
        )
    else:
        graph = PolicyGraph(
            raw_size=_raw_size(policy),
            torque_limit=policy.torque_limit,
            base=_controller(policy),
        )
    return graph.eval()


def _sb3_policy(policy: Any) -> Any:
    """The SB3 policy module of a loaded recurrent agent (its actor's LSTM), or ExportError."""
    module = getattr(policy.model, "policy", None)
    if not hasattr(module, "lstm_actor"):
        raise ExportError(f"cannot export {policy!r}: a recurrent policy without an actor LSTM")
    return module


def _raw_size(controller: Any) -> int:
    from baselines.swingup import SwingUpController, SwingUpV1Controller
    from furuta_gym.batch import SWINGUP_OBS_SIZE
    from furuta_gym.observation import OBS_SIZE

    swingup = isinstance(controller, (SwingUpController, SwingUpV1Controller))
    return SWINGUP_OBS_SIZE if swingup else OBS_SIZE


class _Memoryless(torch.nn.Module):
    def __init__(self, graph: PolicyGraph) -> None:
        super().__init__()
        self.graph = graph

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.graph(observation, observation[:, :0].double())[0]


def export_onnx(
    policy: Any,
    path: str | Path,
    *,
    metadata: dict[str, Any],
    raw_size: int | None = None,
) -> dict[str, str]:
    """Write ``policy`` as an ONNX model at ``path`` (atomically); returns its metadata.

    Parameters
    ----------
    policy : LoadedPolicy or baselines controller
    path : str or Path
        The .onnx file; replaced if it exists (the CLI asks for ``--overwrite``).
    metadata : dict
        Entries written into the model's metadata (values that are not strings
        are written as JSON): the env id and options, the control period (s),
        the torque limit (N·m), the source and its SHA-256, ...
    raw_size : int, optional
        Columns of the observation input (default: the policy's env's, 5 or 7).

    Raises
    ------
    ExportError
        The policy's structure cannot be exported.
    """
    import onnx

    graph = policy_graph(policy)
    n_obs = graph.raw_size if raw_size is None else int(raw_size)
    graph.raw_size = n_obs
    obs = torch.zeros((1, n_obs), dtype=torch.float32)
    if graph.memory:
        module: torch.nn.Module = graph
        args: tuple = (obs, torch.zeros((1, graph.state_size), dtype=torch.float64))
        inputs, outputs = ["observation", "state"], ["action", "next_state"]
    else:
        module, args = _Memoryless(graph), (obs,)
        inputs, outputs = ["observation"], ["action"]
    buffer = io.BytesIO()
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation; tracer notes
        torch.onnx.export(
            module,
            args,
            # torch annotates ``f`` as a path only; its TorchScript exporter (dynamo=False)
            # writes to a binary file object as well (torch's stubs are too narrow).
            buffer,  # type: ignore[arg-type]
            dynamo=False,
            input_names=inputs,
            output_names=outputs,
            dynamic_axes={name: {0: "batch"} for name in inputs + outputs},
            opset_version=OPSET,
            do_constant_folding=True,
        )
    model = onnx.load_from_string(buffer.getvalue())
    from furuta_gym import __version__

    props = {
        "format": FORMAT,
        "package_version": __version__,
        "observation_layout": list(OBSERVATION_LAYOUT[:n_obs]),
        "action": "normalized motor torque T1 / torque_limit, in [-1, 1]",
        "state_layout": list(graph.state_layout),
        "state_reset": "all zeros" if graph.memory else "no state (memoryless)",
        **metadata,
    }
    text = {k: v if isinstance(v, str) else json.dumps(v) for k, v in props.items()}
    onnx.helper.set_model_props(model, text)
    model.producer_name = "furuta-gym"
    model.producer_version = __version__
    model.doc_string = str(metadata.get("source", ""))
    onnx.checker.check_model(model)
    atomic_write(Path(path), model.SerializeToString())
    return text


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of an exported policy (JSON entries decoded)."""
    import onnx

    model = onnx.load(str(path), load_external_data=False)
    out: dict[str, Any] = {}
    for prop in model.metadata_props:
        try:
            out[prop.key] = json.loads(prop.value)
        except ValueError:
            out[prop.key] = prop.value
    return out


def controller_sha256(controller: Any) -> str:
    """The SHA-256 of what a controller's graph is built from (class, matrices, settings)."""
    import hashlib

    part = _controller(controller)
    data = {
        "class": f"{type(controller).__module__}.{type(controller).__qualname__}",
        "dt": controller.dt,
        "torque_limit": controller.torque_limit,
        "buffers": {k: v.tolist() for k, v in part.state_dict().items()},
        "constants": {
            k: v for k, v in vars(part).items() if isinstance(v, (int, float)) and k != "size"
        },
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()
