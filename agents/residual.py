"""Residual reinforcement learning on top of a classical controller.

With ``--residual hinf`` the environment the agent trains in applies::

    a_env = clip(a_policy + a_hinf(obs), -1, 1)

where ``a_hinf`` is the paper's observer-based H∞ controller (16)
(:class:`baselines.controllers.HInfObserverController`) on the raw
observation; ``--residual lqr`` adds :class:`baselines.controllers.LQRController`
instead, and ``--residual swingup`` (FurutaSwingUp-v0) issue 23's swing-up: the torque law on
the reduced energy and its ``lqg-catch`` (:class:`baselines.swingup.SwingUpController`, its
catch's Kalman filter fed the torque applied, see below), so the agent starts from a policy
that swings up on the nominal plant and learns what the nominal model gets wrong.
``swingup-v1`` (:class:`baselines.swingup.SwingUpV1Controller`, issue 16's swing-up with its
LQR catch) is the base the shipped ``ppo-residual-swingup`` was trained on; its metadata names
it. :class:`ResidualVecEnv` does this as an SB3 VecEnvWrapper (under VecNormalize, so the
controller sees unnormalized observations); it passes the done flags as ``episode_start`` so
the controller's compensator memory restarts
with every episode, exactly as at evaluation, where
:class:`agents.policy.LoadedPolicy` adds the same controller's action.

``--residual lqg`` and ``--residual lqg-track`` (:class:`baselines.lqg.LQGController`,
:class:`baselines.lqg_track.LQGTrackController`) have a state the residual must not
corrupt: a Kalman filter on the delay-augmented plant (and lqg-track's reference). The
base runs inside the wrapper on the raw observation (its filter, and the command's
reference, restart with every episode) and :class:`FilteredBase` feeds its prediction the
action the env applied, policy included (clipped as the env clips it); with a zero
residual it is the base alone, bit for bit. ``swingup``'s ``lqg-catch`` is such a filter
too (1 step of design delay), run only while the swing-up is catching and initialized at the
switch: :class:`FilteredBase` corrects it on the rows that are catching. The names are
:data:`agents.bases.RESIDUALS`, the one list the CLI's ``--residual`` choices come from.

With ``limit_observation: true`` in the recipe (:class:`agents.hyperparams.Hyperparams`) the
network is told the torque limit its base is told: :func:`limit_column`, ``τ_limit / τ_run``
(the episode's limit over the run's own ``torque_limit``), is appended to its observation,
by :class:`ResidualVecEnv` in training (each row's drawn limit under ``torque_limit_range``)
and by :class:`agents.policy.LoadedPolicy` at evaluation (the limit ``furuta evaluate`` gives
the base, a ``swingup_torque`` scenario's), so the same value reaches the network in both.
``residual_scale: s`` (0 < s ≤ 1) bounds the residual: ``a_env = clip(s·a_policy + a_base)``,
in both places too (:func:`scaled`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from agents.bases import RESIDUALS, STATEFUL_RESIDUALS, SWINGUP_RESIDUALS
from furuta_gym.policy import Policy

if TYPE_CHECKING:
    from gymnasium import spaces

    from baselines.controllers import Controller

__all__ = [
    "LIMIT_OBSERVATION",
    "RESIDUALS",
    "RESIDUAL_SCALE",
    "STATEFUL_RESIDUALS",
    "SWINGUP_RESIDUALS",
    "EpisodeLimitBase",
    "FilteredBase",
    "ResidualVecEnv",
    "feed_applied",
    "gate_policy",
    "limit_column",
    "make_residual",
    "scaled",
]

#: the recipe key that bounds the residual (:func:`scaled`)
RESIDUAL_SCALE = "residual_scale"


def scaled(policy_action: np.ndarray, scale: float) -> np.ndarray:
    """The policy's action times ``residual_scale`` (float32; unchanged, bit for bit, at 1)."""
    if scale == 1.0:
        return policy_action
    return (np.float32(scale) * np.asarray(policy_action, dtype=np.float32)).astype(np.float32)


#: the recipe key (:class:`agents.hyperparams.Hyperparams`) that tells the network the limit
LIMIT_OBSERVATION = "limit_observation"


def limit_column(limits: Any, nominal: float, n: int) -> np.ndarray:
    """The column :data:`LIMIT_OBSERVATION` appends to the network's observation.

    Parameters
    ----------
    limits : float or array_like
        The torque limit each row's base is told, N·m: one for every row, or shape (n,).
    nominal : float
        The run's own torque limit (``metadata.json``'s ``control``), N·m.
    n : int
        Rows.

    Returns
    -------
    numpy.ndarray
        ``limits / nominal``, shape (n, 1), float32 (1 at the run's own limit).

    Raises
    ------
    ValueError
        For a limit or nominal that is not finite and positive.
    """
    values = np.broadcast_to(np.asarray(limits, dtype=np.float64).reshape(-1), (n,))
    if not (np.isfinite(nominal) and nominal > 0) or not np.all(np.isfinite(values) & (values > 0)):
        raise ValueError(f"torque limits must be finite and positive, got {values} / {nominal}")
    return (values / float(nominal)).astype(np.float32).reshape(n, 1)


def make_residual(name: str, *, dt: float, torque_limit: float) -> Controller | FilteredBase:
    """The base controller called ``name``, for a control period ``dt`` (s) and torque limit (N·m).

    Raises
    ------
    ValueError
        For an unknown name.
    """
    if name == "hinf":
        from baselines.controllers import HInfObserverController

        return HInfObserverController(dt=dt, torque_limit=torque_limit)
    if name == "lqr":
        from baselines.controllers import LQRController

        return LQRController(dt=dt, torque_limit=torque_limit)
    if name == "lqg":
        from baselines.lqg import LQGController

        return FilteredBase(LQGController(dt=dt, torque_limit=torque_limit))
    if name == "lqg-track":
        from baselines.lqg_track import LQGTrackController

        return FilteredBase(LQGTrackController(dt=dt, torque_limit=torque_limit))
    if name in ("swingup", "swingup-pump"):
        from baselines.swingup import CATCH_LQG_DESIGN, SwingUpController

        swingup = SwingUpController(dt=dt, torque_limit=torque_limit)
        gated = name == "swingup-pump"
        return FilteredBase(swingup, delay=int(CATCH_LQG_DESIGN["delay"]), gated=gated)
    if name == "swingup-v1":
        from baselines.swingup import SwingUpV1Controller

        return SwingUpV1Controller(dt=dt, torque_limit=torque_limit)
    raise ValueError(f"unknown residual base {name!r}; valid: {', '.join(RESIDUALS)}")


class FilteredBase:
    """A base whose Kalman filter is fed the torque the env applied, not its own command.

    ``lqg`` and ``lqg-track`` (:mod:`baselines.lqg`, :mod:`baselines.lqg_track`) predict the
    plant's next state from the torque they command: ``ξ_{k+1} = A x̂_{k|k} + Bu u_k`` with
    ``u_k`` their own (unclipped) torque, as they run alone. Under a residual the env applies
    ``a = clip(a_policy + a_base)``, so after the base's step :meth:`applied` adds what the
    prediction missed, ``Bu · τ (a − a_base)`` (τ the torque limit, ``a_base`` the base's
    clipped action). The filter then predicts with the torque the env actually applied
    during the step (the env delays the readings, never the torque: the filter's delay
    states model that), under the base's own saturation convention. With a zero residual
    ``a = a_base`` exactly, the correction is 0 and the base runs bit for bit as alone.

    ``swingup`` (:class:`baselines.swingup.SwingUpController`) runs its ``lqg-catch`` filter
    (the same form, 1 step of design delay) only on the rows that are catching, from a state
    set at the switch; :meth:`applied` corrects those rows only (the others' filter state is
    unused and is set afresh at the next switch).

    Parameters
    ----------
    controller : StateSpaceController or SwingUpController
        An ``lqg``-family controller (its state ``xi`` is the filter's prediction on the
        delay-augmented plant of :func:`baselines.lqg.augmented_plant`), or the swing-up with
        an ``lqg``-family catch (its ``xi`` the catch's, its ``catching`` the rows it runs on).
    delay : int
        The filter's design delay, steps (default :data:`baselines.lqg.DESIGN_DELAY`,
        ``lqg``'s; ``lqg-catch``'s is :data:`baselines.swingup.CATCH_LQG_DESIGN`'s).
    gated : bool
        ``swingup-pump``: the residual acts only while the swing-up pumps; on the rows that
        are catching :meth:`gate` zeroes it, so near upright the catch runs alone (its filter
        then needs no correction). Default False.

    Raises
    ------
    ValueError
        If the controller's filter state does not have the augmented plant's order, or if
        ``gated`` and the controller has no catch.
    """

    def __init__(self, controller: Any, *, delay: int | None = None, gated: bool = False) -> None:
        from baselines.lqg import DESIGN_DELAY, augmented_plant

        self.controller = controller
        self.name = controller.name
        self.gated = bool(gated)
        if self.gated and not hasattr(controller, "catching"):
            raise ValueError(f"{controller.name} has no catch to gate the residual by")
        if self.gated:
            self.name = f"{controller.name}-pump"
        self.dt = controller.dt
        self.torque_limit = controller.torque_limit
        #: True for a swing-up: only its catching rows run (and are fed) the filter
        self._switched = hasattr(controller, "catching")
        _, Bu, _, _ = augmented_plant(controller.dt, DESIGN_DELAY if delay is None else delay)
        order = int(controller.xi.shape[1])
        if Bu.shape != (order, 1):
            raise ValueError(
                f"{controller.name}: its filter has {order} states, "
                f"the delay-augmented plant {Bu.shape[0]}"
            )
        self._Bu = Bu[:, 0].copy()

    def reset(self) -> None:
        """Clear the filter of every row (new episodes)."""
        self.controller.reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The base's action (see :meth:`baselines.controllers.Controller.predict`); follow
        it with :meth:`applied` once the action the env applies is known."""
        return self.controller.predict(observation, state, episode_start, deterministic)

    def applied(self, base_action: np.ndarray, action: np.ndarray) -> None:
        """Feed the filter the action the env applied this step.

        Parameters
        ----------
        base_action : numpy.ndarray
            What :meth:`predict` returned this step, shape (N, 1), normalized torque.
        action : numpy.ndarray
            The action the env applies, shape (N, 1), in [-1, 1].
        """
        delta = np.asarray(action, dtype=np.float64).reshape(-1) - np.asarray(
            base_action, dtype=np.float64
        ).reshape(-1)
        if delta.shape != (self.controller.xi.shape[0],):
            raise ValueError(
                f"expected {self.controller.xi.shape[0]} actions, got {np.shape(action)}"
            )
        if self._switched:  # the swing-up: the filter runs on the catching rows only
            delta = np.where(self.controller.catching, delta, 0.0)
        if np.any(delta != 0.0):
            self.controller.xi = self.controller.xi + np.outer(self.torque_limit * delta, self._Bu)

    def gate(self, policy_action: np.ndarray) -> np.ndarray:
        """The policy's action as the env gets it: 0 on the rows catching when gated (call
        after :meth:`predict`, which decides them), else unchanged."""
        if not self.gated:
            return policy_action
        catching = np.asarray(self.controller.catching, dtype=bool).reshape(-1, 1)
        return np.where(catching, np.float32(0.0), policy_action).astype(policy_action.dtype)

    @property
    def torque_input(self) -> np.ndarray:
        """``Bu`` (nc, 1): how a torque (N·m) applied beyond the base's own enters its filter."""
        return self._Bu[:, None].copy()

    def discrete_realization(self) -> Any:
        """The base's realization alone (:attr:`torque_input` adds the residual's torque;
        :func:`agents.linearize.linearize_policy` closes it)."""
        return self.controller.discrete_realization()


class EpisodeLimitBase:
    """The ``swingup`` base, told each env row's torque limit for its episode.

    For training envs with ``torque_limit_range`` (:class:`furuta_gym.config.FurutaConfig`),
    whose limit is drawn per episode: the swing-up pumps with the limit it is told and
    normalizes its torque by it, and ``furuta evaluate`` tells a residual's base the
    scenario's limit (the ``swingup_torque`` levels), so in training each row's base is told
    its episode's limit as well. The network is never told: its observation is the env's.

    One batched base runs every row: the swing-up reads its limit only elementwise (the pump's
    amplitude, its clip, the normalization; :class:`FilteredBase`'s correction), so it is
    given the rows' limits as an array, which is the base built with each row's limit alone,
    bit for bit (tests/agents/test_residual_swingup.py).

    Parameters
    ----------
    name : {"swingup", "swingup-pump"}
        The base (:func:`make_residual`).
    dt : float
        Control period, s.
    limits : callable
        Returns the rows' torque limits now, N·m, shape (N,).

    Raises
    ------
    ValueError
        For another base (their limit is not checked to be read elementwise).
    """

    def __init__(self, name: str, *, dt: float, limits: Any) -> None:
        if name not in ("swingup", "swingup-pump"):
            raise ValueError(f"a per-episode torque limit is supported on swingup, not {name!r}")
        self.base = cast(FilteredBase, make_residual(name, dt=dt, torque_limit=0.2))
        self.name = name
        self.dt = float(dt)
        self._limits = limits

    def reset(self) -> None:
        """Clear every row's memory (new episodes)."""
        self.base.reset()

    def _tell(self, n: int) -> np.ndarray:
        limits = np.asarray(self._limits(), dtype=np.float64).reshape(-1).copy()
        if limits.shape != (n,) or not np.all(np.isfinite(limits) & (limits > 0)):
            raise ValueError(f"expected {n} positive torque limits, got {limits}")
        # (an array where a float is declared: every use of it is elementwise, see above)
        for part in (self.base, self.base.controller):
            setattr(part, "torque_limit", limits)  # noqa: B010
        return limits

    @property
    def torque_limit(self) -> np.ndarray:
        """The rows' torque limits of the last step, N·m."""
        return np.asarray(self.base.torque_limit)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The base's action (N, 1) on every row, each with its episode's limit."""
        self._tell(np.asarray(observation).shape[0])
        return self.base.predict(observation, state, episode_start, deterministic)

    def applied(self, base_action: np.ndarray, action: np.ndarray) -> None:
        """Feed the base's filter the action the env applied (:meth:`FilteredBase.applied`)."""
        self.base.applied(base_action, action)

    def gate(self, policy_action: np.ndarray) -> np.ndarray:
        """:meth:`FilteredBase.gate`."""
        return self.base.gate(policy_action)


def gate_policy(base: Any, policy_action: np.ndarray) -> np.ndarray:
    """The policy's part of the action as the env applies it: ``swingup-pump``'s base zeroes
    it while catching (:meth:`FilteredBase.gate`); every other base leaves it."""
    if isinstance(base, (FilteredBase, EpisodeLimitBase)):
        return base.gate(policy_action)
    return policy_action


def feed_applied(base: Any, base_action: np.ndarray, action: np.ndarray) -> None:
    """Tell a stateful base (:class:`FilteredBase`, :class:`EpisodeLimitBase`) the action the
    env applied; others ignore it."""
    if isinstance(base, (FilteredBase, EpisodeLimitBase)):
        base.applied(base_action, action)


class ResidualVecEnv(VecEnvWrapper):
    """Adds a controller's action to the agent's, then clips to the action space.

    Parameters
    ----------
    venv : VecEnv
        Furuta environments (raw observations).
    controller : object
        Has ``predict(obs, episode_start=...) -> (action, None)`` and
        ``reset()`` (a :mod:`baselines.controllers` controller).
    raw_observations : callable, optional
        Returns the envs' raw observations (N, 5) now, for envs whose
        observation is the agent's (``mask_theta1``, ``history``): the
        controller reads the raw sensors, as at evaluation. Default: the
        observations the envs return.
    limits : callable, optional
        ``limit_observation``: returns the rows' torque limits now, N·m, shape (N,) (the
        training batch's, drawn per episode under ``torque_limit_range``); the observations
        (and each ``terminal_observation``, with its ended episode's limit) get
        :func:`limit_column` appended. Default: the envs' observations unchanged.
    nominal_limit : float, optional
        The run's own torque limit, N·m (required with ``limits``).
    scale : float
        ``residual_scale``: the policy's action is multiplied by it (:func:`scaled`). Default 1.
    """

    action_space: spaces.Box  # (the Furuta envs' torque box; for the type checker)

    def __init__(
        self,
        venv: VecEnv,
        controller: Policy,
        raw_observations: Any = None,
        limits: Any = None,
        nominal_limit: float | None = None,
        scale: float = 1.0,
    ) -> None:
        space = None
        if limits is not None:
            if nominal_limit is None:
                raise ValueError("limits need the run's own torque limit (nominal_limit)")
            from gymnasium import spaces as gym_spaces

            base = venv.observation_space
            assert isinstance(base, gym_spaces.Box)
            space = gym_spaces.Box(
                np.concatenate([base.low, np.zeros(1, dtype=np.float32)]),
                np.concatenate([base.high, np.full(1, np.inf, dtype=np.float32)]),
                dtype=np.float32,
            )
        super().__init__(venv, observation_space=space)
        self.controller = controller
        self._raw = raw_observations
        self._limits = limits
        self._nominal = float(nominal_limit) if nominal_limit is not None else math.nan
        self.scale = float(scale)
        self._episode_limits: np.ndarray | None = None  # the limit column the last obs got
        self._obs: np.ndarray | None = None
        self._starts = np.ones(self.num_envs, dtype=bool)
        self._low = np.asarray(self.action_space.low, dtype=np.float32)
        self._high = np.asarray(self.action_space.high, dtype=np.float32)

    def _told(self, obs: np.ndarray) -> np.ndarray:
        """``obs`` with the rows' limit column (``limits`` given), else unchanged."""
        if self._limits is None:
            return obs
        column = limit_column(self._limits(), self._nominal, self.num_envs)
        self._episode_limits = column
        return np.concatenate([np.asarray(obs, dtype=np.float32), column], axis=1)

    def reset(self) -> np.ndarray:
        obs = cast(np.ndarray, self.venv.reset())  # a Box observation space: one array
        self.controller.reset()
        self._obs = obs if self._raw is None else self._raw()
        self._starts = np.ones(self.num_envs, dtype=bool)
        return self._told(obs)

    def base_action(self) -> np.ndarray:
        """The controller's action on the current observations (advances its memory)."""
        if self._obs is None:
            raise RuntimeError("reset the environment before stepping it")
        action, _ = self.controller.predict(self._obs, episode_start=self._starts)
        self._starts = np.zeros(self.num_envs, dtype=bool)
        return action

    def step_async(self, actions: np.ndarray) -> None:
        policy = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)
        base = self.base_action()
        policy = gate_policy(self.controller, scaled(policy, self.scale))
        total = np.clip(policy + base, self._low, self._high)
        feed_applied(self.controller, base, total)
        self.venv.step_async(total)

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs if self._raw is None else self._raw()
        self._starts = np.asarray(dones, dtype=bool).copy()
        if self._limits is not None:
            ended = self._episode_limits  # the limits of the episodes this step ended
            assert ended is not None  # (set by reset)
            for i, info in enumerate(infos):
                if "terminal_observation" in info:
                    last = np.asarray(info["terminal_observation"], dtype=np.float32)
                    info["terminal_observation"] = np.concatenate([last, ended[i]])
        return self._told(obs), rewards, dones, infos
