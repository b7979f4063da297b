"""Magnetic Driving Commands (MDC, section 5.1): the coils and who presses them.

The device
----------
Two coils stand left and right of the pendulum. The user's switches SW1 (left)
and SW2 (right) energize them, giving the command ``c ∈ {-1, 0, +1}``
(-1 = SW1 pressed, +1 = SW2 pressed). The right coil stands on the +θ2 side,
so ``c = +1`` pulls the pendulum toward +θ2 and, under a balancing
controller, turns the disk toward +θ1 (clockwise, fig. 11).

Model (:class:`MDCParams`)
--------------------------
* Coil current, normalized to 1 when on, follows a first-order lag
  ``τ_coil di/dt = s - i`` with ``s ∈ {0, 1}`` the switch (τ_coil = 30 ms by
  default: a small coil's L/R). It is integrated exactly.
* The attraction is a torque on the pendulum joint, proportional to the
  current squared and to the inverse square of the air gap, which shrinks as
  the pendulum leans toward the coil:

      T2 = m g l_cg w0 [ i_R² (g0 / gap_R)² - i_L² (g0 / gap_L)² ]
      gap_R = max(g0 - a sin θ2, g_min),   gap_L = max(g0 + a sin θ2, g_min)

  with g0 the air gap at upright, a the height of the ferromagnetic
  attachment above the pivot and g_min a floor standing for contact.
* Sizing: the paper models the perturbation as "θ2 is modified as θ2 + w"
  (section 4.1), which in the nonlinear plant is a torque ``m g l_cg w``.
  ``w0`` is that equivalent tilt for one coil at full current with the
  pendulum upright: 5 mrad by default. Under the paper's controller (16) this
  gives the magnitudes of figs. 8-9 (pendulum under 1°, disk over 25° per
  2-second press); see tests/baselines.
* The reported ``w(t) = T2_magnets / (m g l_cg)`` is the true equivalent tilt.

Within one control step the magnets' torque is evaluated on each 1 ms RK4
substep at the substep's start angle and its mid-time coil current.

Command sources
---------------
Chosen with the environment option ``commands=``; each draws only from the
environment's ``np_random`` at reset:

* ``"none"``: no presses.
* ``"pulses"``: a scripted train like fig. 11: right presses, then left
  (:class:`PulsesConfig`).
* ``"telegraph"``: random presses (:class:`TelegraphConfig`).
* ``"operator"``: a person who wants the disk at a target angle
  (:class:`OperatorConfig`).
* ``"manual"``: set from outside with ``env.unwrapped.set_command(c)`` (used
  by ``furuta play``).

Scripted and random schedules are drawn for the first ``horizon`` seconds of
an episode (120 s by default); after it the switches stay released and the
operator's target stays where it is.

Bounds (:func:`check_bounds`, checked when the env is made): ``horizon`` at
most :data:`MAX_HORIZON` (3600 s); every press, pause and hold at least one
control step (``mean_pause``, the shortest telegraph press, the shortest
pulse and pulse period, the shortest operator hold); the operator's
``reaction_delay`` at most :data:`MAX_REACTION_DELAY` (2 s, a ring buffer of
that many steps); and the longest schedule these allow at most
:data:`MAX_SCHEDULE_ROWS` rows. So one reset draws a bounded schedule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numba as nb
import numpy as np

from furuta_gym.params import FurutaParams

__all__ = [
    "COMMAND_SOURCES",
    "MAX_HORIZON",
    "MAX_REACTION_DELAY",
    "MAX_SCHEDULE_ROWS",
    "MDCParams",
    "OperatorConfig",
    "PulsesConfig",
    "TelegraphConfig",
    "check_bounds",
    "command_config",
    "draw_schedule",
    "uniform",
]

COMMAND_SOURCES = ("none", "pulses", "telegraph", "operator", "manual")

#: Longest command ``horizon``, s: an hour (the registered episodes last 10 to 20 s).
MAX_HORIZON = 3600.0
#: Longest operator ``reaction_delay``, s (the kernel keeps that many steps of readings).
MAX_REACTION_DELAY = 2.0
#: Most rows a schedule may have in the worst case its options allow (16 MB).
MAX_SCHEDULE_ROWS = 1_000_000


def _check_horizon(obj: Any) -> None:
    if obj.horizon > MAX_HORIZON:
        raise ValueError(
            f"{type(obj).__name__}.horizon must be at most {MAX_HORIZON:g} s, got {obj.horizon:g}"
        )


def _check_fields(obj: Any, positive: tuple[str, ...] = (), skip: tuple[str, ...] = ()) -> None:
    name = type(obj).__name__
    for f in fields(obj):
        if f.name in skip:
            continue
        value = getattr(obj, f.name)
        items = value if isinstance(value, tuple) else (value,)
        for v in items:
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)):
                raise ValueError(f"{name}.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(v):
                raise ValueError(f"{name}.{f.name} must be finite, got {value!r}")
            if v < 0.0 or (f.name in positive and v == 0.0):
                kind = "positive" if f.name in positive else "non-negative"
                raise ValueError(f"{name}.{f.name} must be {kind}, got {value!r}")
        if isinstance(value, tuple) and (len(value) != 2 or value[0] > value[1]):
            raise ValueError(f"{name}.{f.name} must be a (low, high) pair, got {value!r}")


@dataclass(frozen=True)
class MDCParams:
    """The MDC coils (section 5.1). Lengths in m, times in s, angles in rad.

    Parameters
    ----------
    w0 : float
        Equivalent tilt of one coil at full current, pendulum upright, rad.
        The torque is ``m g l_cg w0``. Scale it for weaker or stronger magnets.
    tau_coil : float
        Time constant of the coil current, s.
    gap : float
        Air gap between the attachment and a coil at θ2 = 0, m.
    arm : float
        Height of the ferromagnetic attachment above the pendulum pivot, m.
    min_gap : float
        Smallest gap the force law uses (contact), m.
    """

    w0: float = 5e-3
    tau_coil: float = 0.03
    gap: float = 0.03
    arm: float = 0.30
    min_gap: float = 0.003

    def __post_init__(self) -> None:
        _check_fields(self, positive=("tau_coil", "gap", "arm", "min_gap"))
        if self.min_gap >= self.gap:
            raise ValueError(f"MDCParams.min_gap ({self.min_gap}) must be below gap ({self.gap})")


# Layout of the magnet coefficient vector (one row per env).
M_TAU0 = 0  # m g l_cg w0, N·m
M_GAP = 1  # g0, m
M_ARM = 2  # a, m
M_MIN_GAP = 3  # g_min, m
M_MGL = 4  # m g l_cg, N·m per rad (to report w)
M_DECAY_HALF = 5  # exp(-h / (2 τ_coil)) for the RK4 substep h
M_DECAY_FULL = 6  # exp(-h / τ_coil)
N_MAG = 7


def magnet_coefficients(mdc: MDCParams, params: FurutaParams, substep: float) -> np.ndarray:
    """Pack the magnet model for the compiled kernel, for an RK4 substep ``substep`` (s)."""
    return np.array(
        [
            params.mgl * mdc.w0,
            mdc.gap,
            mdc.arm,
            mdc.min_gap,
            params.mgl,
            math.exp(-0.5 * substep / mdc.tau_coil),
            math.exp(-substep / mdc.tau_coil),
        ]
    )


@nb.njit(cache=True, inline="always")
def unpack_magnets(row):
    """A magnet coefficient row (N_MAG,) as a tuple of floats, for the compiled kernel.

    (A tuple is not reference-counted on every inlined call, as an array row is.)
    """
    return (
        row[M_TAU0],
        row[M_GAP],
        row[M_ARM],
        row[M_MIN_GAP],
        row[M_MGL],
        row[M_DECAY_HALF],
        row[M_DECAY_FULL],
    )


@nb.njit(cache=True, inline="always")
def magnet_torque(mag, th2, i_left, i_right):
    """Torque of the two coils on the pendulum joint, N·m (positive toward +θ2).

    ``mag`` is a row of :func:`magnet_coefficients` or its :func:`unpack_magnets` tuple.
    """
    if i_left == 0.0 and i_right == 0.0:
        return 0.0  # both coils off, the common case: no sin(θ2) to compute
    s = math.sin(th2)
    g0 = mag[M_GAP]
    torque = 0.0
    if i_right != 0.0:
        r = g0 / max(g0 - mag[M_ARM] * s, mag[M_MIN_GAP])
        torque += i_right * i_right * r * r
    if i_left != 0.0:
        r = g0 / max(g0 + mag[M_ARM] * s, mag[M_MIN_GAP])
        torque -= i_left * i_left * r * r
    return mag[M_TAU0] * torque


# --------------------------------------------------------------- command sources
@dataclass(frozen=True)
class PulsesConfig:
    """Fig. 11's scripted train: presses following ``pattern``, each held ``press`` s.

    Presses start at ``start`` s and are separated by ``pause`` s; each
    duration is jittered by up to ±``jitter`` s from the env's np_random. The
    pattern repeats until ``horizon``.
    """

    start: float = 1.0
    press: float = 2.0
    pause: float = 1.5
    jitter: float = 0.2
    pattern: tuple[float, ...] = (1.0, 1.0, -1.0, -1.0)
    horizon: float = 120.0

    def __post_init__(self) -> None:
        pattern = tuple(float(c) for c in self.pattern)
        if not pattern or any(c not in (-1.0, 1.0) for c in pattern):
            raise ValueError(f"PulsesConfig.pattern must be a non-empty tuple of ±1, got {pattern}")
        object.__setattr__(self, "pattern", pattern)
        _check_fields(self, positive=("press", "horizon"), skip=("pattern",))
        if self.jitter >= min(self.press, self.pause if self.pause > 0 else self.press):
            raise ValueError("PulsesConfig.jitter must be smaller than press and pause")
        _check_horizon(self)


@dataclass(frozen=True)
class TelegraphConfig:
    """Random presses: released for Exp(``mean_pause``) s, then pressed left or right
    (equally likely) for Uniform(``press``) s."""

    mean_pause: float = 2.0
    press: tuple[float, float] = (0.5, 2.5)
    horizon: float = 120.0

    def __post_init__(self) -> None:
        _check_fields(self, positive=("mean_pause", "horizon"))
        if self.press[0] <= 0.0:
            raise ValueError("TelegraphConfig.press durations must be positive")
        _check_horizon(self)


@dataclass(frozen=True)
class OperatorConfig:
    """A person who wants the disk at a target angle and steers it with the switches.

    The operator looks at the disk (true θ1) with a reaction delay, presses
    right (+1) while the disk is more than ``deadband`` short of the target,
    left (-1) while it is beyond it, and releases inside the deadband. A press
    or release, once made, is held at least ``min_press`` s.

    The target is piecewise constant: it equals the starting disk angle until
    Uniform(``first_step``) s, then jumps by ±Uniform(``step``) rad (sign at
    random, kept within ±``max_excursion`` of the start) every
    Uniform(``hold``) s, until ``horizon``.
    """

    deadband: float = math.radians(3.0)
    reaction_delay: float = 0.2
    min_press: float = 0.2
    first_step: tuple[float, float] = (1.0, 2.0)
    hold: tuple[float, float] = (5.0, 8.0)
    step: tuple[float, float] = (math.radians(20.0), math.radians(45.0))
    max_excursion: float = math.radians(90.0)
    horizon: float = 120.0

    def __post_init__(self) -> None:
        _check_fields(self, positive=("horizon", "max_excursion"))
        if self.hold[0] <= 0.0:
            raise ValueError("OperatorConfig.hold durations must be positive")
        if self.step[1] > self.max_excursion:
            raise ValueError("OperatorConfig.step must not exceed max_excursion")
        _check_horizon(self)
        if self.reaction_delay > MAX_REACTION_DELAY:
            raise ValueError(
                f"OperatorConfig.reaction_delay must be at most {MAX_REACTION_DELAY:g} s, "
                f"got {self.reaction_delay!r}"
            )


_CONFIGS: dict[str, type | None] = {
    "none": None,
    "pulses": PulsesConfig,
    "telegraph": TelegraphConfig,
    "operator": OperatorConfig,
    "manual": None,
}


def command_config(source: str, options: Mapping[str, Any] | Any | None = None):
    """Validate a command source name and its options; return its config (or None).

    ``options`` is a mapping of the config's fields, or a config instance.
    Unknown names raise ValueError listing the valid ones.
    """
    if source not in _CONFIGS:
        raise ValueError(
            f"unknown commands={source!r}; valid sources: {', '.join(COMMAND_SOURCES)}"
        )
    cls = _CONFIGS[source]
    if cls is None:
        if options:
            raise ValueError(f"commands={source!r} takes no command_options, got {options!r}")
        return None
    if options is None:
        return cls()
    if isinstance(options, cls):
        return options
    if not isinstance(options, Mapping):
        raise TypeError(f"command_options must be a mapping or {cls.__name__}, got {options!r}")
    valid = [f.name for f in fields(cls)]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(
            f"unknown command_options {unknown} for commands={source!r}; valid: {', '.join(valid)}"
        )
    kwargs = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    return cls(**kwargs)


def check_bounds(source: str, config: Any, dt: float) -> None:
    """Refuse command options whose schedule would be too long to draw (ValueError).

    Every press, pause and hold must last at least one control step ``dt`` (s),
    and the most rows the options allow (each loop of :func:`draw_schedule`
    moves time on by at least its shortest cycle) at most
    :data:`MAX_SCHEDULE_ROWS`. The message names the option and the bound.
    """
    if config is None:
        return
    name = type(config).__name__
    shortest: list[tuple[str, float]] = []
    if source == "pulses":
        shortest = [
            ("press - jitter (the shortest press)", config.press - config.jitter),
            (
                "press + pause - 2 jitter (the shortest period)",
                config.press + config.pause - 2.0 * config.jitter,
            ),
        ]
        cycles = 2, shortest[1][1]
    elif source == "telegraph":
        shortest = [("mean_pause", config.mean_pause), ("press[0]", config.press[0])]
        cycles = 2, config.press[0]
    elif source == "operator":
        shortest = [("hold[0]", config.hold[0])]
        cycles = 1, config.hold[0]
    else:
        return
    for what, value in shortest:
        if value < dt * (1.0 - 1e-9):
            raise ValueError(
                f"{name}.{what} must be at least one control step ({dt:g} s), got {value:g}"
            )
    per_cycle, cycle = cycles  # rows a loop of draw_schedule adds, and its shortest time
    rows = per_cycle * (math.ceil(config.horizon / cycle) + 1)
    if rows > MAX_SCHEDULE_ROWS:
        raise ValueError(
            f"{name}: horizon {config.horizon:g} s with presses or holds as short as these "
            f"allows a schedule of {rows} rows, more than {MAX_SCHEDULE_ROWS}: shorten the "
            "horizon or lengthen the presses"
        )


def uniform(rng: np.random.Generator, low: float, high: float, r: float | None = None) -> float:
    """``rng.uniform(low, high)``, bit for bit, from one draw ``r`` of ``rng.random()``.

    ``low + (high - low) * r`` is numpy's own formula, so a block drawn at once
    with ``rng.random(size)`` gives the numbers that one call per number would
    give (the scalar ``rng.uniform`` call also costs three times
    ``rng.random()``). ``r=None`` draws it now.
    """
    return low + (high - low) * (rng.random() if r is None else r)


def _certain_iterations(remaining: float, longest: float) -> int:
    """How many more loop iterations are certain (at least 1) when each moves time by at
    most ``longest`` s and ``remaining`` s are left before the horizon.

    One iteration is kept as a margin for rounding, so a block of draws of this size is
    always used up and the random stream is the one of drawing number by number.
    """
    return max(1, math.ceil(remaining / longest) - 1)


def draw_schedule(source: str, config: Any, rng: np.random.Generator) -> np.ndarray:
    """Draw one episode's schedule: rows ``(time s, value)``, sorted by time.

    For switch sources the value is the command held from that time on; for
    the operator it is the target disk angle (rad). Sources without a
    schedule return an empty (0, 2) array. Draws only from ``rng``.

    The pulses and the operator draw their uniform numbers in blocks of
    iterations that are certain to run (:func:`_certain_iterations`), in the
    order of one draw at a time: the schedules are the same as drawing number
    by number, at a fraction of the cost (a reset of FurutaNav-v0 draws about
    60 numbers).
    """
    events: list[tuple[float, float]] = []
    if source == "pulses":
        t = config.start
        k = 0
        horizon, jitter, pattern = config.horizon, config.jitter, config.pattern
        longest = config.press + config.pause + 2.0 * jitter
        while t < horizon:
            block = rng.random((_certain_iterations(horizon - t, longest), 2))
            for r_press, r_pause in block.tolist():
                # uniform(rng, -1.0, 1.0, r) = -1.0 + 2.0 * r
                press = config.press + jitter * (-1.0 + 2.0 * r_press)
                pause = config.pause + jitter * (-1.0 + 2.0 * r_pause)
                events.append((t, pattern[k % len(pattern)]))
                events.append((t + press, 0.0))
                t += press + pause
                k += 1
    elif source == "telegraph":
        # Exponential and uniform draws alternate: drawn one by one.
        t = rng.exponential(config.mean_pause)
        while t < config.horizon:
            direction = 1.0 if rng.random() < 0.5 else -1.0
            press = uniform(rng, *config.press)
            events.append((t, direction))
            events.append((t + press, 0.0))
            t += press + rng.exponential(config.mean_pause)
    elif source == "operator":
        target = 0.0
        events.append((0.0, target))
        t = uniform(rng, *config.first_step)
        horizon, excursion = config.horizon, config.max_excursion
        (step_low, step_high), (hold_low, hold_high) = config.step, config.hold
        step_span, hold_span = step_high - step_low, hold_high - hold_low
        while t < horizon:
            block = rng.random((_certain_iterations(horizon - t, hold_high), 3))
            for r_jump, r_sign, r_hold in block.tolist():
                jump = step_low + step_span * r_jump  # uniform(rng, *config.step, r_jump)
                sign = 1.0 if r_sign < 0.5 else -1.0
                if abs(target + sign * jump) > excursion:
                    sign = -sign
                target += sign * jump
                events.append((t, target))
                t += hold_low + hold_span * r_hold  # uniform(rng, *config.hold, r_hold)
    return np.array(events, dtype=np.float64).reshape(-1, 2)


@nb.njit(cache=True, inline="always")
def advance_schedule(sched, n_events, ptr, t, value):
    """Consume the events of ``sched`` (rows (time, value)) due by time ``t``.

    Returns the new pointer and the value now in force.
    """
    while ptr < n_events and sched[ptr, 0] <= t + 1e-9:
        value = sched[ptr, 1]
        ptr += 1
    return ptr, value


@nb.njit(cache=True, inline="always")
def operator_press(error_seen, pressed, held_for, deadband, min_press):
    """The operator's switch decision from the perceived error target - θ1 (rad)."""
    if held_for < min_press:
        return pressed
    if error_seen > deadband:
        return 1.0
    if error_seen < -deadband:
        return -1.0
    return 0.0
