"""Episode metrics: upright-holding, disk-tracking and effort.

A metric is a property of one episode, computed from its trace: the values
the environment reports in ``info`` after every step k = 1..T (true state,
command, target, applied torque, w). Training callbacks and the experiments
both call :func:`episode_metrics`, so there is one definition of each.

Notation: θ2_k, θ1_k, θ̇1_k are the true angles and disk rate after step k;
c_k is ``info["command"]`` after step k (the switch state at that time); u_k
is the motor torque applied during step k; r_k the target; T the number of
steps taken; H = max(T, horizon) the nominal episode length (``horizon`` is
the registered max_episode_steps, so an early fall counts the missing steps
as "not upright"); Δt the control period.

Upright-holding (true angles, degrees)
    ``fell``          1 if the episode terminated (|θ2| > θ2_limit or divergence), else 0
    ``rms_theta2``    sqrt( (1/T) Σ_k θ2_k² )
    ``max_theta2``    max_k |θ2_k|
    ``uptime``        (1/H) · #{k : |θ2_k| < 1°}
Disk-tracking
    ``rms_tracking``  sqrt( mean over k with a target of (θ1_k - r_k)² ), degrees
                      (NaN without a target)
    ``agreement``     #{k : c_k ≠ 0 and sign(θ̇1_k) = c_k} / #{k : c_k ≠ 0}
                      (NaN without presses)
    ``response_delay`` mean over presses (maximal runs of equal nonzero c) of the
                      time from the press's first step to the first step of the
                      run with c·θ̇1 > 0.05 rad/s, s; a press with no response
                      counts its whole duration (NaN without presses)
Effort
    ``rms_torque``    sqrt( (1/T) Σ_k u_k² ), N·m
    ``saturation``    (1/T) · #{k : |u_k| ≥ (1 - 1e-6)·torque_limit}
    ``smoothness``    std_k (u_k - u_{k-1}) over k = 2..T, N·m (0 if T < 2)
Swing-up (FurutaSwingUp-v0; defined for every episode, see :func:`swingup_metrics`)
    ``swung_up``      1 if the episode ran its full horizon H and θ2 was within 1° of
                      upright from some step k* with k*·Δt ≤ 8 s to the end, else 0
    ``time_to_upright`` k*·Δt, the time from which |θ2| < 1° holds to the end, s
                      (NaN when the last step is not upright or the episode ended early)
    ``max_theta1``    max_k |θ1_k|, degrees (the cable's concern)
    ``work``          Σ_k |u_k θ̇1_k| Δt, the motor's mechanical work in either direction, J

θ2 is wrapped to [-π, π) first (:func:`furuta_gym.batch.wrap_angle`): a pendulum that
swung over the top is upright at θ2 = 2π too. The hold and nav episodes end at
|θ2| > 0.35 rad, so the wrap changes nothing there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "METRICS",
    "SWINGUP_DEADLINE",
    "SWINGUP_METRICS",
    "EpisodeTrace",
    "TraceRecorder",
    "episode_metrics",
    "swingup_metrics",
]

#: name -> (unit, short description), in report order.
METRICS: dict[str, tuple[str, str]] = {
    "fell": ("", "episode ended by a fall"),
    "rms_theta2": ("deg", "RMS pendulum angle"),
    "max_theta2": ("deg", "largest |pendulum angle|"),
    "uptime": ("", "fraction of the episode with |θ2| < 1°"),
    "rms_tracking": ("deg", "RMS disk error to the operator's target"),
    "agreement": ("", "fraction of pressed time the disk turns the commanded way"),
    "response_delay": ("s", "time from a press to the disk turning that way"),
    "rms_torque": ("N·m", "RMS motor torque"),
    "saturation": ("", "fraction of steps at the torque limit"),
    "smoothness": ("N·m", "std of the torque's step-to-step change"),
}

UPRIGHT_DEG = 1.0
RESPONSE_RATE = 0.05  # rad/s


@dataclass
class EpisodeTrace:
    """What happened in one episode, one row per step (after the step).

    Attributes
    ----------
    dt : float
        Control period, s.
    state : ndarray (T, 4)
        True ``[θ1, θ̇1, θ2, θ̇2]``.
    command, target, torque, w : ndarray (T,)
        Command c, target (NaN: none), applied torque u (N·m), the magnets' w (rad).
    terminated : bool
        The episode ended by a fall or divergence.
    torque_limit : float
        N·m.
    horizon : int
        Nominal episode length in steps (0: the trace's own length).
    """

    dt: float
    state: np.ndarray
    command: np.ndarray
    target: np.ndarray
    torque: np.ndarray
    w: np.ndarray
    terminated: bool
    torque_limit: float
    horizon: int = 0

    def __post_init__(self) -> None:
        T = len(self.state)
        self.state = np.asarray(self.state, dtype=np.float64).reshape(T, 4)
        for name in ("command", "target", "torque", "w"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (T,):
                raise ValueError(f"EpisodeTrace.{name} must have shape ({T},), got {value.shape}")
            setattr(self, name, value)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"EpisodeTrace.dt must be positive, got {self.dt!r}")
        if not np.all(np.isfinite(self.state)):
            raise ValueError("EpisodeTrace.state must be finite")

    @property
    def time(self) -> np.ndarray:
        """Time after each step, s."""
        return self.dt * np.arange(1, len(self.state) + 1)

    def __len__(self) -> int:
        return len(self.state)


@dataclass
class TraceRecorder:
    """Collects an :class:`EpisodeTrace` from the info dicts of ``env.step``.

    Example
    -------
    >>> rec = TraceRecorder.for_env(env, horizon=1000)
    >>> obs, info = env.reset(seed=0)
    >>> while True:
    ...     obs, r, terminated, truncated, info = env.step(policy(obs))
    ...     rec.record(info)
    ...     if terminated or truncated:
    ...         break
    >>> episode_metrics(rec.trace(terminated))
    """

    dt: float
    torque_limit: float
    horizon: int = 0
    _rows: list[tuple[Any, ...]] = field(default_factory=list)

    @classmethod
    def for_env(cls, env: Any, horizon: int | None = None) -> TraceRecorder:
        """A recorder with the control period and torque limit of a Furuta env."""
        unwrapped = getattr(env, "unwrapped", env)
        config = unwrapped.config
        if horizon is None:
            spec = getattr(env, "spec", None)
            horizon = (spec.max_episode_steps if spec is not None else None) or 0
        return cls(dt=config.dt, torque_limit=config.torque_limit, horizon=int(horizon))

    def record(self, info: dict[str, Any]) -> None:
        """Append one step from an env's info dict."""
        target = info["target"]
        self._rows.append(
            (
                info["state"],
                info["command"],
                math.nan if target is None else target,
                info["torque"],
                info["w"],
            )
        )

    def clear(self) -> None:
        self._rows.clear()

    def __len__(self) -> int:
        return len(self._rows)

    def trace(self, terminated: bool) -> EpisodeTrace:
        """The episode so far (``terminated``: whether it ended by a fall)."""
        if not self._rows:
            raise ValueError("no steps recorded")
        state, command, target, torque, w = zip(*self._rows, strict=True)
        return EpisodeTrace(
            dt=self.dt,
            state=np.array(state),
            command=np.array(command),
            target=np.array(target),
            torque=np.array(torque),
            w=np.array(w),
            terminated=bool(terminated),
            torque_limit=self.torque_limit,
            horizon=self.horizon,
        )


def episode_metrics(trace: EpisodeTrace) -> dict[str, float]:
    """Every metric of :data:`METRICS` for one episode (see the module docstring)."""
    T = len(trace)
    if T == 0:
        raise ValueError("an episode needs at least one step")
    theta1, rate1, theta2 = trace.state[:, 0], trace.state[:, 1], _wrap(trace.state[:, 2])
    theta2_deg = np.degrees(theta2)
    H = max(T, trace.horizon)
    out: dict[str, float] = {
        "fell": float(trace.terminated),
        "rms_theta2": float(np.sqrt(np.mean(theta2_deg**2))),
        "max_theta2": float(np.max(np.abs(theta2_deg))),
        "uptime": float(np.count_nonzero(np.abs(theta2_deg) < UPRIGHT_DEG) / H),
    }

    has_target = np.isfinite(trace.target)
    if has_target.any():
        err = np.degrees(theta1[has_target] - trace.target[has_target])
        out["rms_tracking"] = float(np.sqrt(np.mean(err**2)))
    else:
        out["rms_tracking"] = math.nan

    c = trace.command
    pressed = c != 0
    if pressed.any():
        out["agreement"] = float(np.mean(np.sign(rate1[pressed]) == c[pressed]))
        out["response_delay"] = float(np.mean(_response_delays(c, rate1, trace.dt)))
    else:
        out["agreement"] = math.nan
        out["response_delay"] = math.nan

    u = trace.torque
    out["rms_torque"] = float(np.sqrt(np.mean(u**2)))
    out["saturation"] = float(np.mean(np.abs(u) >= (1 - 1e-6) * trace.torque_limit))
    out["smoothness"] = float(np.std(np.diff(u))) if T >= 2 else 0.0
    out.update(swingup_metrics(trace))
    return out


def _response_delays(command: np.ndarray, rate: np.ndarray, dt: float) -> list[float]:
    """Delay of each press (maximal run of one nonzero command), s."""
    delays = []
    change = np.flatnonzero(np.diff(command) != 0) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [len(command)]])
    for start, stop in zip(starts, stops, strict=True):
        c = command[start]
        if c == 0:
            continue
        responding = np.flatnonzero(c * rate[start:stop] > RESPONSE_RATE)
        delays.append((responding[0] if responding.size else stop - start) * dt)
    return delays


# ------------------------------------------------------------------ swing-up (issue 16)
#: Swing-up deadline, s: an episode is ``swung_up`` if it is upright for good by then.
SWINGUP_DEADLINE = 8.0

#: The swing-up metrics, also part of METRICS (name -> (unit, short description)).
SWINGUP_METRICS: dict[str, tuple[str, str]] = {
    "swung_up": ("", f"upright within 1° by {SWINGUP_DEADLINE:g} s, and held to the end"),
    "time_to_upright": ("s", "time from which |θ2| < 1° holds to the end"),
    "max_theta1": ("deg", "largest |disk angle|"),
    "work": ("J", "the motor's mechanical work, Σ |u θ̇1| Δt"),
}
METRICS.update(SWINGUP_METRICS)


def _wrap(theta: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-π, π), rad (as :func:`furuta_gym.batch.wrap_angle`)."""
    return theta - 2.0 * np.pi * np.floor((theta + np.pi) / (2.0 * np.pi))


def swingup_metrics(trace: EpisodeTrace, deadline: float = SWINGUP_DEADLINE) -> dict[str, float]:
    """``swung_up``, ``time_to_upright``, ``max_theta1`` and ``work`` of one episode.

    Parameters
    ----------
    trace : EpisodeTrace
    deadline : float
        Latest time to upright that counts as a swing-up, s (default 8 s of
        FurutaSwingUp-v0's 10).

    See the module docstring for the formulas.
    """
    T = len(trace)
    if T == 0:
        raise ValueError("an episode needs at least one step")
    up = np.abs(np.degrees(_wrap(trace.state[:, 2]))) < UPRIGHT_DEG
    full = not trace.terminated and T >= trace.horizon
    t_up = math.nan
    if full and up[-1]:
        down = np.flatnonzero(~up)
        first = 0 if down.size == 0 else int(down[-1]) + 1  # index of step k* - 1
        t_up = (first + 1) * trace.dt
    return {
        "swung_up": float(t_up <= deadline + 1e-9),  # NaN compares False
        "time_to_upright": t_up,
        "max_theta1": float(np.degrees(np.max(np.abs(trace.state[:, 0])))),
        "work": float(np.sum(np.abs(trace.torque * trace.state[:, 1])) * trace.dt),
    }
