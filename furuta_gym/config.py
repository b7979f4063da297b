"""Configuration shared by the single and the vector Furuta environments.

Every environment option is a field of :class:`FurutaConfig`; both
``FurutaEnv(**options)`` and ``FurutaVectorEnv(num_envs, **options)`` build
one, so they cannot drift apart. Unknown options raise TypeError listing the
valid ones; invalid values raise ValueError naming the option.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from furuta_gym.commands import MDCParams, check_bounds, command_config
from furuta_gym.observation import check_command_filter
from furuta_gym.params import FurutaParams
from furuta_gym.safeio import short
from furuta_gym.sensors import MAX_DELAY, SensorConfig
from furuta_gym.tasks import HOLD, NAV, SWINGUP, TASKS, Task

__all__ = [
    "MAX_SUBSTEPS",
    "REWARD_PRESETS",
    "SENSOR_RANGE_NAMES",
    "TASKS",
    "FurutaConfig",
    "RewardWeights",
    "params_name",
]

_DEFAULT_COMMANDS = {HOLD: "none", NAV: "operator", SWINGUP: "none"}
#: Most RK4 substeps per control step (``1 / (control_hz * sim_dt)``; 10 by default).
MAX_SUBSTEPS = 1000
#: Default disk-angle (cable) limit per task, rad; see ``theta1_limit``.
_DEFAULT_THETA1_LIMIT = {HOLD: math.inf, NAV: math.inf, SWINGUP: 2.0 * math.pi}
_NAMED_PARAMS = {"table2": FurutaParams.table2, "paper_fit": FurutaParams.paper_fit}
#: The sensor and actuator settings ``sensor_ranges`` can draw per episode (units: rad, steps,
#: N·m); ``measurement_delay`` is drawn as a whole number of steps, low and high included.
SENSOR_RANGE_NAMES = ("angle_noise_std", "measurement_delay", "torque_noise_std")


def params_name(name: str, names: tuple[str, ...] = tuple(_NAMED_PARAMS)) -> str:
    """The spelling of a named parameter set: ``name``, or its ``-`` → ``_`` respelling.

    One spelling everywhere (env option, ``furuta design --params``): ``paper_fit``,
    after :meth:`FurutaParams.paper_fit`. ``"paper-fit"`` is accepted with a warning
    naming the right one; anything else raises ValueError listing ``names``.
    """
    if name in names:
        return name
    respelled = name.replace("-", "_")
    if respelled in names:
        warnings.warn(
            f"params {short(name)} is spelled {short(respelled)}; using {short(respelled)}",
            stacklevel=3,
        )
        return respelled
    raise ValueError(f"unknown params={short(name)}; valid: {', '.join(names)}")


@dataclass(frozen=True)
class RewardWeights:
    """Weights and scales of the reward (see the Rewards section of FurutaEnv).

    ``reward = max(0, 1 - theta2·(θ2/θ2_limit)² - rate·min(1, (θ̇1/rate_scale)²)
    - effort·(T1/torque_limit)² - track·min(1, ((θ1 - target)/track_scale)²))``,
    the last term only when the command source has a target (the operator).

    Every step's reward is in [0, 1], so ending an episode early (a fall) can
    never pay: it only forfeits the rewards of the steps not played. The rate
    and effort weights are 1 (they were 0.05, and a policy using three times
    the torque of the paper's controller then lost 1e-4 of its return); the
    rate term is the action-smoothness cost on the disk, the effort term the
    energy cost. Evaluation never uses the reward (:mod:`furuta_gym.metrics`).
    """

    theta2: float = 1.0
    rate: float = 1.0
    effort: float = 1.0
    track: float = 0.5
    rate_scale: float = 10.0  # rad/s
    track_scale: float = math.pi / 2  # rad

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(
                    f"reward_weights[{short(f.name)}] must be a finite number, got {short(v)}"
                )
            if v < 0 or (f.name.endswith("_scale") and v == 0):
                raise ValueError(
                    f"reward_weights[{short(f.name)}] must be positive, got {short(v)}"
                )


#: Named ``reward_weights`` (FurutaEnv's Rewards). ``"tracking"`` (FurutaNav-v0, issue 24):
#: the operator's target weighs 0.8 at a scale of 45° instead of 0.5 at 90°, so each
#: degree² of mean-square tracking error costs 0.8/45² per step. Over a 2000-step episode
#: (20 s) an RMS tracking of 15° then costs 178 of return and 10° costs 79 (a gap of 99,
#: against 15 with the default weights); errors beyond 45° cost the full 0.8, which leaves
#: 0.2 per step for holding upright, so holding still pays far from the target.
REWARD_PRESETS = {"tracking": {"track": 0.8, "track_scale": math.pi / 4}}


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {short(value)}")
    if value <= 0:
        raise ValueError(f"{name} must be positive, got {short(value)}")
    return float(value)


def _non_negative(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {short(value)}")
    if value < 0:
        raise ValueError(f"{name} must be >= 0, got {short(value)}")
    return float(value)


@dataclass(frozen=True)
class FurutaConfig:
    """All options of the Furuta environments (units in brackets).

    Parameters
    ----------
    task : {"hold", "nav", "swingup"}
        ``"hold"``: keep the pendulum upright, no commands. ``"nav"``: keep it
        upright while the operator's commands steer the disk to a target.
        ``"swingup"``: swing the pendulum up from hanging and hold it there
        (see :mod:`furuta_gym.envs`, FurutaSwingUp-v0).
    params : FurutaParams or {"table2", "paper_fit"}
        Nominal plant parameters (default Table 2 as printed).
    param_ranges : mapping of name -> (low, high), optional
        Domain randomization: at every reset each named field of FurutaParams
        or MDCParams is drawn uniformly from its range with np_random.
    param_mixture : mapping of name -> (value, probability), optional
        A mixture on top of the draws: at every reset, after ``param_ranges``,
        each named field takes ``value`` with ``probability`` (one more uniform
        draw from np_random per entry) and keeps its draw (or nominal value)
        otherwise; e.g. ``{"w0": (0.0, 0.2)}``: the magnets off in a fifth of
        the episodes. Empty (the default): the draws and the random stream of
        ``param_ranges`` alone.
    mdc : MDCParams or mapping, optional
        The magnet coils (default MDCParams()).
    commands : {"none", "pulses", "telegraph", "operator", "manual"}, optional
        Command source; default "none" for hold and "operator" for nav.
    command_options : mapping, optional
        Fields of the source's config (PulsesConfig, TelegraphConfig,
        OperatorConfig), within the bounds of
        :func:`furuta_gym.commands.check_bounds` (horizon <= 3600 s, presses
        and pauses >= one control step).
    control_hz : float
        Control (step) rate [Hz], 100 by default.
    sim_dt : float
        RK4 substep [s], 1 ms by default; 1/control_hz must be a whole
        number of substeps, at most :data:`MAX_SUBSTEPS` (1000).
    torque_limit : float
        Motor torque at action ±1 [N·m] (0.2 by default).
    torque_noise_std : float
        Std of Gaussian noise added to the motor torque [N·m], held per step.
    encoder_counts : int
        Counts per revolution of each encoder (0: no quantization).
    angle_noise_std : float or (float, float)
        Std of Gaussian noise on the θ1, θ2 readings [rad].
    measurement_delay : int
        Delay of the readings [control steps].
    velocity_cutoff : float
        Cutoff of the velocity filter [rad/s].
    privileged : bool
        Observe the true state (ablations).
    init_tilt : float
        θ2 at reset is drawn from Uniform(-init_tilt, init_tilt) [rad]
        (swingup: π + Uniform(-init_tilt, init_tilt), hanging).
    theta2_limit : float
        The episode terminates when |θ2| exceeds it [rad]. Swingup: no
        termination on θ2; the coils only act while the wrapped |θ2| is below it.
    theta1_limit : float, optional
        The episode terminates when |θ1| exceeds it [rad] (the pendulum
        encoder's cable); default ∞ for hold and nav, 2π for swingup.
    reward_weights : mapping or str, optional
        Fields of RewardWeights, or the name of a preset of :data:`REWARD_PRESETS`
        (``"tracking"``: the operator's target weighted for tracking, FurutaNav-v0).
    sensor_ranges : mapping of name -> (low, high), optional
        Per-episode randomization of the sensors and the actuator: at every
        reset each named setting of :data:`SENSOR_RANGE_NAMES` is drawn
        uniformly from its range with np_random (after ``param_ranges``),
        replacing the fixed option of the same name for that episode:
        ``angle_noise_std`` [rad] (one std for both encoders),
        ``measurement_delay`` [control steps, whole numbers, both ends
        included], ``torque_noise_std`` [N·m].
    torque_limit_range : (float, float), optional
        Per-episode randomization of the torque limit: at every reset it is drawn
        uniformly from (low, high), N·m, with np_random (after ``sensor_ranges``) and
        replaces ``torque_limit`` for that episode, as the ``swingup_torque`` scenarios set
        it: T1 = action·limit, the torque noise clipped to it, the effort penalty relative to
        it. A controller built for the env (``for_env``) is built with ``torque_limit``; a
        residual's base is told each episode's limit (:mod:`agents.residual`), as
        ``furuta evaluate`` tells it a scenario's. Default None.
    mask_theta1 : bool
        Put 0 in place of the absolute disk angle θ1 in the observation. The
        physics does not depend on θ1, so a network that sees it learns a
        false "home" at θ1 = 0; θ̇1 is still observed. For agents only: the
        baselines need the raw reading (:mod:`furuta_gym.observation`).
    history : int
        Observe the last ``history`` observations and actions (0: the
        current observation only); layout in :mod:`furuta_gym.observation`.
    command_filter : float
        Time constant τ_c (s) of a low-passed command appended to the observation
        (:mod:`furuta_gym.observation`); 0 (the default): none.
    """

    task: Task = HOLD
    params: FurutaParams = field(default_factory=FurutaParams.table2)
    param_ranges: tuple[tuple[str, float, float], ...] = ()
    param_mixture: tuple[tuple[str, float, float], ...] = ()
    mdc: MDCParams = field(default_factory=MDCParams)
    commands: str | None = None
    command_options: Any = None
    control_hz: float = 100.0
    sim_dt: float = 1e-3
    torque_limit: float = 0.2
    torque_noise_std: float = 0.0
    encoder_counts: int = 16000
    angle_noise_std: Any = 0.0
    measurement_delay: int = 0
    velocity_cutoff: float = 50.0
    privileged: bool = False
    init_tilt: float = 0.05
    theta2_limit: float = 0.35
    theta1_limit: float | None = None
    reward_weights: Any = None
    sensor_ranges: tuple[tuple[str, float, float], ...] = ()
    torque_limit_range: tuple[float, float] | None = None
    mask_theta1: bool = False
    history: int = 0
    command_filter: float = 0.0

    @classmethod
    def from_options(cls, **options: Any) -> FurutaConfig:
        """Build from keyword options; unknown names raise TypeError listing the valid ones."""
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise TypeError(f"unknown Furuta env option(s) {unknown}; valid options: {valid}")
        return cls(**options)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.task not in TASKS:
            raise ValueError(f"unknown task={short(self.task)}; valid tasks: {', '.join(TASKS)}")
        params = self.params
        if isinstance(params, str):
            params = _NAMED_PARAMS[params_name(params)]()
        if not isinstance(params, FurutaParams):
            raise ValueError(f"params must be FurutaParams or a name, got {short(params)}")
        set_(self, "params", params)
        mdc = self.mdc
        if isinstance(mdc, Mapping):
            mdc = dataclasses.replace(MDCParams(), **dict(mdc))
        if not isinstance(mdc, MDCParams):
            raise ValueError(f"mdc must be MDCParams or a mapping, got {short(mdc)}")
        set_(self, "mdc", mdc)
        set_(self, "param_ranges", self._check_ranges(self.param_ranges))
        set_(self, "param_mixture", self._check_mixture(self.param_mixture))
        commands = self.commands if self.commands is not None else _DEFAULT_COMMANDS[self.task]
        set_(self, "commands", commands)
        set_(self, "command_options", command_config(commands, self.command_options))
        set_(self, "control_hz", _positive("control_hz", self.control_hz))
        set_(self, "sim_dt", _positive("sim_dt", self.sim_dt))
        ratio = 1.0 / (self.control_hz * self.sim_dt)
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"1/control_hz = {1 / self.control_hz} s must be a whole number of "
                f"sim_dt = {self.sim_dt} s substeps"
            )
        if round(ratio) > MAX_SUBSTEPS:
            raise ValueError(
                f"sim_dt = {self.sim_dt} s makes {round(ratio)} RK4 substeps a control step; "
                f"at most {MAX_SUBSTEPS} (sim_dt >= {1 / (self.control_hz * MAX_SUBSTEPS):g} s "
                f"at control_hz = {self.control_hz:g})"
            )
        check_bounds(commands, self.command_options, 1.0 / self.control_hz)
        set_(self, "torque_limit", _positive("torque_limit", self.torque_limit))
        set_(self, "torque_noise_std", _non_negative("torque_noise_std", self.torque_noise_std))
        set_(self, "init_tilt", _non_negative("init_tilt", self.init_tilt))
        set_(self, "theta2_limit", _positive("theta2_limit", self.theta2_limit))
        if self.theta2_limit > math.pi:
            # The observed θ2 is wrapped to [-π, π]: a larger limit would let the true angle
            # run on past it while the observation saturates. Rejected, not wrapped.
            raise ValueError(f"theta2_limit must be at most π rad, got {self.theta2_limit}")
        if self.init_tilt >= self.theta2_limit:
            raise ValueError(
                f"init_tilt ({self.init_tilt}) must be below theta2_limit ({self.theta2_limit})"
            )
        theta1_limit = self.theta1_limit
        if theta1_limit is None:
            theta1_limit = _DEFAULT_THETA1_LIMIT[self.task]
        if theta1_limit != math.inf:
            theta1_limit = _positive("theta1_limit", theta1_limit)
        set_(self, "theta1_limit", float(theta1_limit))
        weights = self.reward_weights
        # The swing-up pumps at full torque: its penalties weigh 0.05 (FurutaSwingUpEnv's Rewards).
        base = RewardWeights(rate=0.05, effort=0.05) if self.task == SWINGUP else None
        if isinstance(weights, str):
            if weights not in REWARD_PRESETS:
                raise ValueError(
                    f"unknown reward_weights preset {short(weights)}; valid: "
                    f"{', '.join(REWARD_PRESETS)} (or a mapping of RewardWeights fields)"
                )
            weights = REWARD_PRESETS[weights]
        if weights is None:
            weights = base or RewardWeights()
        elif isinstance(weights, Mapping):
            valid = [f.name for f in fields(RewardWeights)]
            unknown = sorted(set(weights) - set(valid))
            if unknown:
                raise ValueError(f"unknown reward_weights {unknown}; valid: {valid}")
            weights = dataclasses.replace(base, **weights) if base else RewardWeights(**weights)
        if not isinstance(weights, RewardWeights):
            raise ValueError(f"reward_weights must be a mapping, got {short(weights)}")
        set_(self, "reward_weights", weights)
        # Validates the sensor options (raises ValueError naming them).
        self.sensors  # noqa: B018
        set_(self, "sensor_ranges", self._check_sensor_ranges(self.sensor_ranges))
        set_(self, "torque_limit_range", self._check_torque_range(self.torque_limit_range))
        if not isinstance(self.mask_theta1, (bool, np.bool_)):
            raise ValueError(f"mask_theta1 must be a bool, got {short(self.mask_theta1)}")
        set_(self, "mask_theta1", bool(self.mask_theta1))
        history = self.history
        if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or history < 0:
            raise ValueError(f"history must be a whole number of steps >= 0, got {short(history)}")
        set_(self, "history", int(history))
        set_(self, "command_filter", check_command_filter(self.command_filter))

    def _check_sensor_ranges(self, ranges: Any) -> tuple[tuple[str, float, float], ...]:
        if ranges is None:
            return ()
        items = ranges.items() if isinstance(ranges, Mapping) else ranges
        out: list[tuple[str, float, float]] = []
        for item in items:
            try:
                name, (low, high) = item
            except (TypeError, ValueError):
                raise ValueError(
                    f"sensor_ranges entries must be name: (low, high), got {short(item)}"
                ) from None
            if name not in SENSOR_RANGE_NAMES:
                raise ValueError(
                    f"unknown sensor_ranges key {short(name)}; valid: {list(SENSOR_RANGE_NAMES)}"
                )
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in (low, high)):
                raise ValueError(
                    f"sensor_ranges[{short(name)}] must be two numbers, got {short(item)}"
                )
            low, high = float(low), float(high)
            if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low <= high):
                raise ValueError(
                    f"sensor_ranges[{short(name)}] must be finite with 0 <= low <= high, "
                    f"got ({low}, {high})"
                )
            if name == "measurement_delay" and high > MAX_DELAY:
                raise ValueError(
                    f"sensor_ranges['measurement_delay'] must stay within {MAX_DELAY} steps, "
                    f"got ({low}, {high})"
                )
            if name == "measurement_delay" and not (low.is_integer() and high.is_integer()):
                raise ValueError(
                    f"sensor_ranges['measurement_delay'] must be whole steps, got ({low}, {high})"
                )
            if any(name == n for n, _, _ in out):
                raise ValueError(f"sensor_ranges names {short(name)} twice")
            out.append((name, low, high))
        return tuple(out)

    def _check_torque_range(self, limits: Any) -> tuple[float, float] | None:
        if limits is None:
            return None
        try:
            low, high = limits
        except (TypeError, ValueError):
            raise ValueError(
                f"torque_limit_range must be (low, high) in N·m, got {short(limits)}"
            ) from None
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in (low, high)):
            raise ValueError(f"torque_limit_range must be two numbers, got {short(limits)}")
        low, high = float(low), float(high)
        if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= high):
            raise ValueError(
                f"torque_limit_range must be finite with 0 < low <= high, got ({low}, {high})"
            )
        return low, high

    @staticmethod
    def _named_pairs(option: str, entries: Any, pair: str) -> list[tuple[str, float, float]]:
        """``option``'s entries ``name: (a, b)`` as (name, float a, float b), each name a
        field of FurutaParams or MDCParams; ValueError naming ``option`` if not."""
        items = entries.items() if isinstance(entries, Mapping) else entries
        valid = [f.name for f in fields(FurutaParams)] + [f.name for f in fields(MDCParams)]
        out: list[tuple[str, float, float]] = []
        for item in items:
            try:
                name, (first, second) = item
                first, second = float(first), float(second)
            except (TypeError, ValueError):
                raise ValueError(
                    f"{option} entries must be name: ({pair}), got {short(item)}"
                ) from None
            if name not in valid:
                raise ValueError(f"unknown {option} key {short(name)}; valid: {valid}")
            out.append((name, first, second))
        return out

    def _check_ranges(self, ranges: Any) -> tuple[tuple[str, float, float], ...]:
        if ranges is None:
            return ()
        out = self._named_pairs("param_ranges", ranges, "low, high")
        for name, low, high in out:
            if not (math.isfinite(low) and math.isfinite(high) and low <= high):
                raise ValueError(f"param_ranges[{short(name)}] must be finite with low <= high")
        # Check that both ends give valid parameters (raises ValueError naming the field).
        for end in (1, 2):
            self.draw_params(lambda lo, hi, end=end: (lo, hi)[end - 1], tuple(out), ())
        return tuple(out)

    def _check_mixture(self, mixture: Any) -> tuple[tuple[str, float, float], ...]:
        if mixture is None:
            return ()
        out = self._named_pairs("param_mixture", mixture, "value, probability")
        for name, value, prob in out:
            if not (math.isfinite(value) and 0.0 <= prob <= 1.0):
                raise ValueError(
                    f"param_mixture[{short(name)}] must be a finite value and a probability "
                    f"in [0, 1], got ({value}, {prob})"
                )
        # Check that the values give valid parameters (raises ValueError naming the field).
        if out:
            self.draw_params(lambda lo, hi: lo, self.param_ranges, tuple(out))
        return tuple(out)

    @property
    def randomized(self) -> bool:
        """Whether the plant or magnet parameters are drawn at every reset."""
        return bool(self.param_ranges or self.param_mixture)

    # ------------------------------------------------------------------ derived
    @property
    def sensors(self) -> SensorConfig:
        """The measurement model."""
        return SensorConfig(
            encoder_counts=self.encoder_counts,
            noise_std=self.angle_noise_std,
            delay=self.measurement_delay,
            velocity_cutoff=self.velocity_cutoff,
            privileged=self.privileged,
        )

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_hz

    @property
    def substeps(self) -> int:
        """RK4 substeps per control step."""
        return round(1.0 / (self.control_hz * self.sim_dt))

    @property
    def has_noise(self) -> bool:
        """Whether any per-step randomness is drawn (noise on sensors or torque)."""
        ranged = any(
            high > 0.0 for name, _, high in self.sensor_ranges if name != "measurement_delay"
        )
        return ranged or self.torque_noise_std > 0.0 or any(v > 0.0 for v in self.sensors.noise_std)

    @property
    def max_delay(self) -> int:
        """The largest measurement delay an episode can have [control steps]."""
        ranged = [high for name, _, high in self.sensor_ranges if name == "measurement_delay"]
        return int(max([self.measurement_delay, *ranged]))

    def draw_sensors(self, rng: np.random.Generator) -> tuple[float, float, float, int]:
        """One episode's (σ θ1, σ θ2 [rad], torque noise std [N·m], delay [steps]).

        The settings named in ``sensor_ranges`` are drawn from ``rng`` in that
        order (uniform; the delay an integer in [low, high]); the others are
        the fixed options.
        """
        sig1, sig2 = self.sensors.noise_std
        tnoise, delay = self.torque_noise_std, self.measurement_delay
        for name, low, high in self.sensor_ranges:
            if name == "angle_noise_std":
                sig1 = sig2 = float(rng.uniform(low, high))
            elif name == "torque_noise_std":
                tnoise = float(rng.uniform(low, high))
            else:
                delay = int(rng.integers(int(low), int(high) + 1))
        return sig1, sig2, tnoise, delay

    def draw_params(self, uniform, ranges=None, mixture=None) -> tuple[FurutaParams, MDCParams]:
        """Plant and magnet parameters with each ranged field drawn by ``uniform(low, high)``,
        then each mixture entry's value taken when ``uniform(0, 1)`` < its probability."""
        ranges = self.param_ranges if ranges is None else ranges
        mixture = self.param_mixture if mixture is None else mixture
        if not ranges and not mixture:
            return self.params, self.mdc
        plant_names = {f.name for f in fields(FurutaParams)}
        plant: dict[str, float] = {}
        mdc: dict[str, float] = {}
        for name, low, high in ranges:
            (plant if name in plant_names else mdc)[name] = float(uniform(low, high))
        for name, value, prob in mixture:
            if float(uniform(0.0, 1.0)) < prob:
                (plant if name in plant_names else mdc)[name] = value
        return (
            self.params.replace(**plant) if plant else self.params,
            dataclasses.replace(self.mdc, **mdc) if mdc else self.mdc,
        )
