"""The Furuta pendulum environments FurutaHold-v0 and FurutaNav-v0."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from furuta_gym.batch import (
    F_REWARD,
    F_TERMINATED,
    OBS_RATE_BOUND,
    OBS_THETA1_BOUND,
    FurutaBatch,
)
from furuta_gym.config import FurutaConfig
from furuta_gym.observation import AgentObservation
from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = ["FurutaEnv", "FurutaSwingUpEnv", "action_space", "observation_space", "render_fps"]

_RESET_OPTIONS = ("state",)


def observation_space(task: Task = HOLD) -> spaces.Box:
    """Box of ``[θ1, θ2, θ̇1, θ̇2, command]`` (rad, rad, rad/s, rad/s, -1..1), float32.

    Bounds: |θ1| <= 1e4 rad, |θ2| <= π, rates <= 1e3 rad/s; observations are
    clipped to them. ``task="swingup"`` appends ``sin θ2, cos θ2`` (in [-1, 1])
    and θ2 is the wrapped angle in [-π, π).
    """
    bounds = [OBS_THETA1_BOUND, math.pi, OBS_RATE_BOUND, OBS_RATE_BOUND, 1.0]
    if task == SWINGUP:
        bounds += [1.0, 1.0]
    high = np.array(bounds, dtype=np.float32)
    return spaces.Box(-high, high, dtype=np.float32)


def action_space() -> spaces.Box:
    """Box(-1, 1, (1,), float32): the motor torque as a fraction of ``torque_limit``."""
    return spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)


def render_fps(config: FurutaConfig) -> float:
    """Frames per second of a rendering with one frame per control step: ``control_hz``.

    ``metadata["render_fps"]`` of every Furuta env instance, so that
    ``gymnasium.wrappers.RecordVideo`` writes videos that play in real time.
    An integer when the rate is a whole number of hertz.
    """
    hz = float(config.control_hz)
    return int(hz) if hz.is_integer() else hz


def as_torque_fraction(action: Any) -> float:
    """Validate one action and return it as a float (not yet clipped)."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        u = float(action[0])
    else:
        try:
            a = np.asarray(action)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action must be a real array of shape (1,): {exc}") from None
        if a.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {a.shape}: {action!r}")
        if a.dtype.kind not in "fiu":  # real numbers: not bool, complex, string or object
            raise ValueError(f"action must be real, got dtype {a.dtype}")
        u = float(a[0])
    if not math.isfinite(u):
        raise ValueError(f"action must be finite, got {action!r}")
    return u


class FurutaEnv(gym.Env):
    """The ECP Model 220 Furuta pendulum with magnetic navigation commands.

    ## Description

    The rotary inverted pendulum of Pujol-Vazquez et al. (2018): a motor turns
    a load disk (angle θ1) that carries a pendulum (angle θ2, 0 upright).
    Two coils beside the pendulum (the MDC device, section 5.1) pull it left
    or right when a user presses SW1 or SW2. A controller that balances the
    pendulum must then turn the disk, so the magnetic perturbation becomes a
    navigation command. The nonlinear dynamics (eqs. 6-7, 7 corrected, see
    :mod:`furuta_gym.dynamics`) are integrated by RK4 at 1 kHz; the agent acts
    at 100 Hz.

    * ``FurutaHold-v0`` (``task="hold"``): keep the pendulum upright from a
      small random tilt; no commands.
    * ``FurutaNav-v0`` (``task="nav"``): keep it upright while an operator
      presses the switches to bring the disk to a target angle that only the
      operator knows.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: motor torque T1 = action·torque_limit
    (0.2 N·m by default; the paper does not state the ECP amplifier's limit,
    and the paper's controller needs under 0.07 N·m from the largest initial
    tilt). Out-of-range actions are clipped to [-1, 1]; an action of another
    shape or a non-finite one raises ValueError.

    ## Observation Space

    ``Box((5,), float32)``, what the hardware measures:

    | Num | Observation                            | Unit  |
    |-----|----------------------------------------|-------|
    | 0   | θ1, disk angle from the encoder        | rad   |
    | 1   | θ2, pendulum angle from the encoder    | rad   |
    | 2   | θ̇1 estimate (filtered difference)      | rad/s |
    | 3   | θ̇2 estimate (filtered difference)      | rad/s |
    | 4   | command c: -1 SW1, 0 none, +1 SW2      |       |

    Encoders quantize to 16000 counts/rev; noise and delay are optional
    (:mod:`furuta_gym.sensors`), fixed or drawn per episode
    (``sensor_ranges``). ``privileged=True`` puts the true state in 0-3
    instead. ``info["state"]`` always holds the true ``[θ1, θ̇1, θ2, θ̇2]``.

    For learned agents (:mod:`furuta_gym.observation`): ``mask_theta1=True``
    puts 0 in place of θ1 (the physics does not depend on it), and
    ``history=k`` observes ``Box((6k,))``: the last k observations, newest
    first, then the last k applied actions, newest first
    (``[o_t, ..., o_{t-k+1}, a_{t-1}, ..., a_{t-k}]``).

    ## Rewards

    Per step, on the true state and the applied torque:

        r = max(0, 1 - (θ2/θ2_limit)² - min(1, (θ̇1/10)²) - (T1/torque_limit)²
                   - 0.5·min(1, ((θ1 - target)/(π/2))²))

    The last term only applies when the command source has a target (the
    operator of FurutaNav-v0). Weights and scales are ``reward_weights``
    (:class:`furuta_gym.config.RewardWeights`). Every step's reward lies in
    [0, 1], so a fall, which ends the episode, is never rewarded. The disk
    rate term is the smoothness cost, the torque term the effort cost. The
    reward is a training choice: evaluation never uses it.

    Tracking-aware reward (FurutaNav-v0): ``reward_weights="tracking"``
    (:data:`furuta_gym.config.REWARD_PRESETS`) weighs the target term 0.8 at
    a scale of π/4 (45°) instead of 0.5 at π/2. The target is the operator's
    (``info["target"]``), which the observation never shows: the policy sees
    the command only. Each step then costs ``0.8·(e/45°)²`` for a tracking
    error e below 45°, so over a 20 s episode an RMS tracking of 15° costs
    178 of return and 10° costs 79 (a gap of 99, against 15 under the default
    weights). The default is unchanged.

    ## Starting State

    θ1 = θ̇1 = θ̇2 = 0 and θ2 ~ Uniform(-init_tilt, init_tilt), init_tilt =
    0.05 rad. ``reset(options={"state": x0})`` starts from a given true state.

    ## Episode End

    * Termination: |θ2| > theta2_limit (0.35 rad, 20°), or a non-finite state
      (``info["diverged"] = True``; the state is rolled back, no NaN is
      returned).
    * Truncation: by the registered ``max_episode_steps``: 1000 steps (10 s)
      for FurutaHold-v0, 2000 (20 s) for FurutaNav-v0.

    ## Arguments

    ``gymnasium.make("FurutaNav-v0", **options)`` with the options of
    :class:`furuta_gym.config.FurutaConfig`: ``params``, ``param_ranges``
    (domain randomization, drawn at reset from ``np_random``), ``mdc``,
    ``commands`` ("none", "pulses", "telegraph", "operator", "manual"),
    ``command_options``, ``control_hz``, ``sim_dt``, ``torque_limit``,
    ``torque_noise_std``, ``encoder_counts``, ``angle_noise_std``,
    ``measurement_delay``, ``velocity_cutoff``, ``privileged``,
    ``init_tilt``, ``theta2_limit``, ``reward_weights``, ``sensor_ranges``
    (per-episode angle noise, delay and torque noise, drawn at reset from
    ``np_random``), ``torque_limit_range`` (the torque limit, drawn per episode),
    ``mask_theta1``,
    ``history``, and ``render_mode``
    ("rgb_array", "human"). Unknown options raise TypeError listing the
    valid ones.

    ## Info

    ``state`` (true state), ``w`` (the magnets' equivalent tilt, rad),
    ``pendulum_torque`` (the magnets' torque, N·m), ``command``, ``target``
    (rad; None when the command source has no target), ``torque`` (applied T1, N·m), ``time`` (s)
    and ``diverged``.
    """

    #: ``render_fps`` is replaced per instance by the control rate (see :func:`render_fps`).
    # An instance attribute as in gymnasium's Env (so not a ClassVar); never mutated in place.
    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 100}  # noqa: RUF012

    def __init__(self, task: Task = HOLD, render_mode: str | None = None, **options: Any):
        self.config = FurutaConfig.from_options(task=task, **options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode={render_mode!r}; valid: {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        # Per instance: a frame per control step, so videos play in real time at any control_hz.
        self.metadata = {**type(self).metadata, "render_fps": render_fps(self.config)}
        self.action_space = action_space()
        self._batch = FurutaBatch(self.config, 1)
        agent = AgentObservation(
            1,
            self.config.mask_theta1,
            self.config.history,
            self.config.command_filter,
            dt=self.config.dt,
            raw_size=self._batch.obs.shape[1],
        )
        self._agent = None if agent.identity else agent
        self.observation_space = agent.space(observation_space(self.config.task))
        # Views of the batch's only row, read every step.
        self._obs, self._fs = self._batch.obs[0], self._batch.fs[0]
        self._action = np.zeros(1)
        self._renderer = None

    @property
    def batch(self) -> FurutaBatch:
        """The simulator under this env (a batch of one): arrays of the state, coils, sensors."""
        return self._batch

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # pygame surfaces do not pickle
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._obs, self._fs = self._batch.obs[0], self._batch.fs[0]  # views, again

    # ------------------------------------------------------------------- api
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        state = None
        if options:
            unknown = sorted(set(options) - set(_RESET_OPTIONS))
            if unknown:
                raise ValueError(f"unknown reset options {unknown}; valid: {list(_RESET_OPTIONS)}")
            if options.get("state") is not None:
                state = np.asarray(options["state"], dtype=np.float64)
                if state.shape != (4,) or not np.all(np.isfinite(state)):
                    raise ValueError(
                        f"options['state'] must be 4 finite numbers [θ1, θ̇1, θ2, θ̇2], got {state}"
                    )
        self._batch.reset_env(0, self.np_random, state)
        if self.render_mode == "human":
            self.render()
        if self._agent is not None:
            self._agent.reset(None, self._batch.obs)
            return self._agent.obs[0].copy(), self._batch.info(0)
        return self._obs.copy(), self._batch.info(0)

    def step(self, action: Any):
        self._action[0] = as_torque_fraction(action)
        batch = self._batch
        if batch.step(self._action):
            batch.refill_noise(0, self.np_random)
        if self.render_mode == "human":
            self.render()
        f = self._fs.tolist()
        if self._agent is not None:
            self._agent.push(batch.obs, self._action)
            obs = self._agent.obs[0].copy()
        else:
            obs = self._obs.copy()
        return obs, f[F_REWARD], f[F_TERMINATED] > 0.0, False, batch.info(0, f)

    # -------------------------------------------------------- outside inputs
    def set_command(self, command: int) -> None:
        """Press the switches from outside: -1 (SW1, left), 0, +1 (SW2, right).

        Only with ``commands="manual"``; other sources own the switches.
        """
        if self.config.commands != "manual":
            raise RuntimeError(f"set_command needs commands='manual', not {self.config.commands!r}")
        if command not in (-1, 0, 1):
            raise ValueError(f"command must be -1, 0 or +1, got {command!r}")
        self._batch.set_command(0, float(command))

    def nudge(self, torque: float) -> None:
        """Apply ``torque`` (N·m) to the pendulum joint during the next step (an impulse)."""
        if not math.isfinite(torque):
            raise ValueError(f"torque must be finite, got {torque!r}")
        self._batch.add_pendulum_torque(0, float(torque))

    # ------------------------------------------------------------- rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from furuta_gym.render import FurutaRenderer

            self._renderer = FurutaRenderer(self.render_mode, fps=self.metadata["render_fps"])
        return self._renderer.draw_batch(self._batch, 0)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class FurutaSwingUpEnv(FurutaEnv):
    """FurutaSwingUp-v0: swing the pendulum up from hanging, then hold it upright.

    ## Description

    The plant, sensors, actions, control rate and options of
    :class:`FurutaEnv` (``task="swingup"``), from the other end: the pendulum
    starts hanging down at rest and the agent must pump energy into it with
    the disk, bring it upright and keep it there, without turning the disk
    more than the cable allows. The coils of the MDC sit beside the upright
    pendulum, so they are off while the pendulum is not up: with
    ``commands=`` ("operator", "pulses", ...) the switches act only while the
    wrapped |θ2| is below ``theta2_limit`` (0.35 rad), i.e. navigation once up.

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: motor torque T1 = action·torque_limit,
    0.2 N·m by default as in the other envs. 0.2 N·m swings this pendulum
    up in one to two swings (the environments page's torque table measures it);
    the disk turns less than the cable limit on the way.

    ## Observation Space

    ``Box((7,), float32)``, the measurements of FurutaEnv with θ2 wrapped and
    its sine and cosine appended, so that the observation is continuous
    across θ2 = ±π (the encoder itself counts on, so the velocity estimate
    has no jump):

    | Num | Observation                            | Unit  | Bounds   |
    |-----|----------------------------------------|-------|----------|
    | 0   | θ1, disk angle from the encoder        | rad   | ±1e4     |
    | 1   | θ2 wrapped to [-π, π), 0 upright       | rad   | ±π       |
    | 2   | θ̇1 estimate (filtered difference)      | rad/s | ±1e3     |
    | 3   | θ̇2 estimate (filtered difference)      | rad/s | ±1e3     |
    | 4   | command c: -1 SW1, 0 none, +1 SW2      |       | ±1       |
    | 5   | sin θ2 of the encoder reading          |       | ±1       |
    | 6   | cos θ2 of the encoder reading          |       | ±1       |

    Columns 0-4 mean what they mean in FurutaHold-v0, so its controllers
    read them unchanged (a catch controller sees a small θ2 near upright).

    ## Rewards

    Per step, on the true state and the applied torque:

        r = max(0, (1 - (1 - cos θ2)/2) · (1 - 0.05·min(1, (θ̇1/10)²)
                   - 0.05·(T1/torque_limit)² [- 0.5·min(1, ((θ1 - target)/(π/2))²)]))

    clipped at 0: the height of the pendulum, 0 hanging and 1 upright, times
    the complement of the penalties of FurutaEnv (the last one only with an
    operator's target). The reward is in [0, 1], so ending the episode early
    at the cable limit never pays. The rate and effort weights default to 0.05
    here, not to FurutaEnv's 1: the swing-up pumps at full torque, and weights
    of 1 would zero the reward of every step that does. The weight of the
    height term is ``reward_weights["theta2"]``.

    ## Starting State

    Hanging at rest: θ1 = θ̇1 = θ̇2 = 0 and θ2 = π + Uniform(-init_tilt,
    init_tilt), init_tilt = 0.05 rad, drawn from ``np_random``.
    ``reset(options={"state": x0})`` starts from a given true state.

    ## Episode End

    * Termination: |θ1| > theta1_limit (2π: one turn either way, the pendulum
      encoder's cable), or a non-finite state (``info["diverged"]``). θ2 is
      free: the pendulum may fall and be swung up again.
    * Truncation: after 1000 steps (10 s at 100 Hz, the registered
      ``max_episode_steps``).

    ## Arguments

    The options of :class:`FurutaEnv`, plus ``theta1_limit`` (rad).

    ## Info

    As FurutaEnv.
    """

    def __init__(self, render_mode: str | None = None, **options: Any):
        if "task" in options and options["task"] != SWINGUP:
            raise ValueError(f"FurutaSwingUpEnv has task='swingup', got {options['task']!r}")
        options.pop("task", None)
        super().__init__(task=SWINGUP, render_mode=render_mode, **options)
