"""Episode metrics: upright-holding, navigation, disk-tracking and effort (scoring protocol v3).

A metric is a property of one episode, computed from its trace: the values
the environment reports in ``info`` after every step k = 1..T (true state,
command, target, applied torque, w). Training callbacks and the experiments
both call :func:`episode_metrics`, so there is one definition of each.

Notation: θ2_k, θ1_k, θ̇1_k are the true angles and disk rate after step k;
u_k is the motor torque applied during step k; r_k the target; T the number
of steps taken; H = max(T, horizon) the nominal episode length (``horizon``
is the registered max_episode_steps); Δt the control period; t_k = k·Δt;
θ2_lim the env's fall threshold (``theta2_limit``, 0.35 rad = 20.05°).

The command. ``info["command"]`` after step k is the switch state computed at
the end of step k, i.e. the command that acts during step k + 1 (the env
senses and updates the switches after integrating). So the command that
acted during step k is a_k = ``info["command"]`` after step k - 1, with
a_1 the command at reset (:attr:`EpisodeTrace.command0`). Agreement and
response delay compare θ̇1_k with a_k (protocol v1 compared it with the
next step's command, one step off).

How falls count (the rule of protocol v2: **a fall never improves a metric**)
    * The holding metrics (``rms_theta2``, ``max_theta2``, ``uptime``,
      ``steady_*``, ``held``) are defined over the whole nominal horizon H:
      every step missing after a fall counts at the worst value a surviving
      step can have, |θ2| = θ2_lim (and "not upright"). No surviving step has
      |θ2| > θ2_lim, so a fall can only make these worse.
    * The tracking and effort metrics (``rms_tracking``, ``agreement``,
      ``response_delay``, ``rms_torque``, ``saturation``, ``smoothness``)
      have no worst value (the disk error and torque history after a fall are
      unknown), so they are reported **over surviving episodes only**: a
      fallen episode gives NaN, and every summary shows the survivor count
      (``n_valid``) beside the value. A policy that falls at once therefore
      shows no tracking error instead of a small one.

Upright-holding (true angles, degrees)
    ``fell``          1 if the episode terminated (|θ2| > θ2_lim or divergence), else 0
    ``held``          1 if it did not fall and max_{t_k > t_s} |θ2_k| < 1° (:data:`HELD_DEG`):
                      settled under the paper's "pendulum under 1°" after the
                      settling time t_s = 1 s (:data:`SETTLING_TIME`), else 0.
                      A loop held in a limit cycle by the torque limit does not
                      fall but is not held.
    ``navigated``     the task's success (protocol v3): 1 if the episode is held **and**
                      the disk followed its commands, else 0. With a target (the
                      operator, or any command source with a target): held and
                      ``rms_tracking`` ≤ :data:`NAV_BOUND` (25°). With commands but no
                      target (the pulse train): held and ``agreement`` ≥
                      :data:`NAV_AGREEMENT` (0.8). Without commands (FurutaHold-v0, or
                      a pulse-train episode that never pressed): equal to ``held``.
                      So navigated ≤ held, and a fall is never navigated.
    ``rms_theta2``    sqrt( (1/H) [Σ_{k≤T} θ2_k² + (H - T) θ2_lim²] )
    ``max_theta2``    max_k |θ2_k| (a fall exceeds θ2_lim, so it is the worst)
    ``steady_rms_theta2``, ``steady_max_theta2``
                      the same over the steps with t_k > t_s only (padded in
                      the same way; NaN if H·Δt ≤ t_s)
    ``uptime``        (1/H) · #{k ≤ T : |θ2_k| < 1°}
Disk-tracking (surviving episodes only; NaN after a fall)
    ``rms_tracking``  sqrt( mean over k with a target of (θ1_k - r_k)² ), degrees
                      (NaN without a target)
    ``agreement``     #{k : a_k ≠ 0 and sign(θ̇1_k) = a_k} / #{k : a_k ≠ 0}
                      (NaN without presses)
    ``response_delay`` mean over presses (maximal runs of equal nonzero a) of the
                      time from the press's first step to the first step of the
                      run with a·θ̇1 > 0.05 rad/s, s; a press with no response
                      counts its whole duration (NaN without presses)
Effort (surviving episodes only; NaN after a fall)
    ``rms_torque``    sqrt( (1/T) Σ_k u_k² ), N·m
    ``saturation``    (1/T) · #{k : |u_k| ≥ (1 - 1e-6)·torque_limit}
    ``smoothness``    std_k (u_k - u_{k-1}) over k = 2..T, N·m (0 if T < 2)

The protocol's score of a set of episodes (:func:`protocol_score`), used by
the leaderboard of ``furuta compare`` and by training's selection of its
best model, is lexicographic, lower is better: (fall rate, 1 - navigated
rate, mean RMS tracking over survivors, mean steady RMS θ2). Protocol v2 had
1 - held rate in second place, so a policy upright while ignoring the
operator (75-190° of tracking error) scored as a success; v3 counts the task. The swing-up task has
its own (:func:`swingup_score`, ``protocol_score(..., task="swingup")``):
(1 - swung-up rate, fall rate (the cable), mean time to upright over the
episodes swung up, mean work over survivors).

Swing-up (FurutaSwingUp-v0; defined for every episode, see :func:`swingup_metrics`)
    ``swung_up``      1 if the episode ran its full horizon H and θ2 was within 1° of
                      upright from some step k* with k*·Δt ≤ 8 s to the end, else 0
    ``time_to_upright`` k*·Δt, the time from which |θ2| < 1° holds to the end, s
                      (NaN when the last step is not upright or the episode ended early)
    ``max_theta1``    max_k |θ1_k|, degrees (the cable's concern; survivors)
    ``work``          Σ_k |u_k θ̇1_k| Δt, the motor's mechanical work in either direction, J
                      (survivors)

θ2 is wrapped to [-π, π) first (:func:`furuta_gym.batch.wrap_angle`): a pendulum that
swung over the top is upright at θ2 = 2π too. The hold and nav episodes end at
|θ2| > 0.35 rad, so the wrap changes nothing there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = [
    "HELD_DEG",
    "METRICS",
    "NAV_AGREEMENT",
    "NAV_BOUND",
    "PROTOCOL_SCORE",
    "RANGES",
    "SETTLING_TIME",
    "SURVIVOR_METRICS",
    "SWINGUP_DEADLINE",
    "SWINGUP_METRICS",
    "SWINGUP_PROTOCOL_SCORE",
    "EpisodeTrace",
    "TraceRecorder",
    "episode_metrics",
    "protocol_criteria",
    "protocol_score",
    "swingup_metrics",
    "swingup_score",
]

#: name -> (unit, short description), in report order.
METRICS: dict[str, tuple[str, str]] = {
    "fell": ("", "episode ended by a fall"),
    "held": ("", "no fall, and |θ2| < 1° after the 1 s settling time"),
    "navigated": (
        "",
        "held, and the disk followed the commands (tracking ≤ 25°, or agreement ≥ 0.8)",
    ),
    "rms_theta2": ("deg", "RMS pendulum angle (a fall counts θ2_lim to the horizon)"),
    "max_theta2": ("deg", "largest |pendulum angle|"),
    "steady_rms_theta2": ("deg", "RMS pendulum angle after the 1 s settling time"),
    "steady_max_theta2": ("deg", "largest |pendulum angle| after the 1 s settling time"),
    "uptime": ("", "fraction of the horizon with |θ2| < 1°"),
    "rms_tracking": ("deg", "RMS disk error to the operator's target (survivors)"),
    "agreement": ("", "fraction of pressed time the disk turns the commanded way (survivors)"),
    "response_delay": ("s", "time from a press to the disk turning that way (survivors)"),
    "rms_torque": ("N·m", "RMS motor torque (survivors)"),
    "saturation": ("", "fraction of steps at the torque limit (survivors)"),
    "smoothness": ("N·m", "std of the torque's step-to-step change (survivors)"),
}

#: metrics reported over surviving episodes only (NaN in an episode that fell)
SURVIVOR_METRICS = frozenset(
    {"rms_tracking", "agreement", "response_delay", "rms_torque", "saturation", "smoothness"}
)

#: name -> (lowest, highest) value a metric can take (intervals are clipped to it)
RANGES: dict[str, tuple[float, float]] = {
    name: (0.0, 1.0)
    if name in ("fell", "held", "navigated", "uptime", "agreement", "saturation")
    else (0.0, math.inf)
    for name in METRICS
}

UPRIGHT_DEG = 1.0
#: the bound of the "held" outcome, degrees (the paper's "pendulum under 1°")
HELD_DEG = 1.0
#: the settling time after which the steady-state metrics and "held" are measured, s
SETTLING_TIME = 1.0
RESPONSE_RATE = 0.05  # rad/s
#: the default fall threshold of the envs (FurutaConfig.theta2_limit), rad
THETA2_LIMIT = 0.35
#: The tracking bound of the "navigated" outcome, degrees: an episode with a target is
#: navigated when held and its RMS tracking error is at most this. 1.5× the paper
#: controller's (16) nominal operator tracking, 16.7° (README leaderboard, protocol v2),
#: rounded to 25°; a fixed part of the protocol, never tuned per policy.
NAV_BOUND = 25.0
#: The agreement bound of "navigated" for episodes with commands but no target (the pulse
#: train): held and the disk turning the commanded way over at least this fraction of
#: the pressed time. The paper controller's nominal pulse agreement is 0.97; 0.8 leaves
#: room for the delay of a response, not for a disk that ignores the presses.
NAV_AGREEMENT = 0.8
#: the criteria of :func:`protocol_score`, in order (protocol v3: navigated, not held)
PROTOCOL_SCORE = ("fall_rate", "not_navigated_rate", "rms_tracking", "steady_rms_theta2")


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
        ``info["command"]`` after each step (the command of the *next* step),
        target (NaN: none), applied torque u (N·m), the magnets' w (rad).
    terminated : bool
        The episode ended by a fall or divergence.
    torque_limit : float
        N·m.
    horizon : int
        Nominal episode length in steps (0: the trace's own length).
    command0 : float
        ``info["command"]`` at reset: the command acting during step 1.
    theta2_limit : float
        The env's fall threshold θ2_lim, rad: the value a fallen episode's
        missing steps count at.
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
    command0: float = 0.0
    theta2_limit: float = THETA2_LIMIT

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
        if not (math.isfinite(self.theta2_limit) and self.theta2_limit > 0):
            raise ValueError(
                f"EpisodeTrace.theta2_limit must be positive, got {self.theta2_limit!r}"
            )
        if not np.all(np.isfinite(self.state)):
            raise ValueError("EpisodeTrace.state must be finite")

    @property
    def time(self) -> np.ndarray:
        """Time after each step, s."""
        return self.dt * np.arange(1, len(self.state) + 1)

    @property
    def acting_command(self) -> np.ndarray:
        """a_k, the command that acted during step k (see the module docstring)."""
        return np.concatenate([[float(self.command0)], self.command[:-1]])

    def __len__(self) -> int:
        return len(self.state)


@dataclass
class TraceRecorder:
    """Collects an :class:`EpisodeTrace` from the info dicts of ``env.reset``/``env.step``.

    Example
    -------
    >>> rec = TraceRecorder.for_env(env, horizon=1000)
    >>> obs, info = env.reset(seed=0)
    >>> rec.begin(info)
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
    theta2_limit: float = THETA2_LIMIT
    command0: float = 0.0
    _rows: list[tuple[Any, ...]] = field(default_factory=list)

    @classmethod
    def for_env(cls, env: Any, horizon: int | None = None) -> TraceRecorder:
        """A recorder with the control period, torque limit and fall threshold of an env."""
        unwrapped = getattr(env, "unwrapped", env)
        config = unwrapped.config
        if horizon is None:
            spec = getattr(env, "spec", None)
            horizon = (spec.max_episode_steps if spec is not None else None) or 0
        return cls(
            dt=config.dt,
            torque_limit=config.torque_limit,
            horizon=int(horizon),
            theta2_limit=config.theta2_limit,
        )

    def begin(self, info: dict[str, Any]) -> None:
        """Start an episode from ``env.reset``'s info (its command acts during step 1)."""
        self._rows.clear()
        self.command0 = float(info["command"])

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
        """Forget the recorded steps (a new episode starts)."""
        self._rows.clear()
        self.command0 = 0.0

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
            command0=self.command0,
            theta2_limit=self.theta2_limit,
        )


def _padded_abs_theta2(trace: EpisodeTrace) -> np.ndarray:
    """|θ2_k| in degrees over the horizon H, the steps missing after a fall at θ2_lim."""
    theta2_deg = np.abs(np.degrees(_wrap(trace.state[:, 2])))
    missing = max(len(trace), trace.horizon) - len(trace)
    if missing and trace.terminated:
        theta2_deg = np.concatenate(
            [theta2_deg, np.full(missing, math.degrees(trace.theta2_limit))]
        )
    return theta2_deg


def episode_metrics(trace: EpisodeTrace) -> dict[str, float]:
    """Every metric of :data:`METRICS` for one episode (see the module docstring)."""
    T = len(trace)
    if T == 0:
        raise ValueError("an episode needs at least one step")
    theta1, rate1 = trace.state[:, 0], trace.state[:, 1]
    H = max(T, trace.horizon)
    padded = _padded_abs_theta2(trace)  # length H after a fall, T otherwise
    settle = round(SETTLING_TIME / trace.dt)  # steps k <= settle are the transient
    steady = padded[settle:]
    fell = bool(trace.terminated)
    out: dict[str, float] = {
        "fell": float(fell),
        "held": float(not fell and steady.size > 0 and float(np.max(steady)) < HELD_DEG),
        "rms_theta2": float(np.sqrt(np.mean(padded**2))),
        "max_theta2": float(np.max(padded)),
        "steady_rms_theta2": float(np.sqrt(np.mean(steady**2))) if steady.size else math.nan,
        "steady_max_theta2": float(np.max(steady)) if steady.size else math.nan,
        "uptime": float(np.count_nonzero(padded[:T] < UPRIGHT_DEG) / H),
    }
    out.update(swingup_metrics(trace))
    if fell:
        out.update(dict.fromkeys(sorted(SURVIVOR_METRICS), math.nan))
        out["navigated"] = 0.0
        return {name: out[name] for name in METRICS}

    has_target = np.isfinite(trace.target)
    if has_target.any():
        err = np.degrees(theta1[has_target] - trace.target[has_target])
        out["rms_tracking"] = float(np.sqrt(np.mean(err**2)))
    else:
        out["rms_tracking"] = math.nan

    a = trace.acting_command
    pressed = a != 0
    if pressed.any():
        out["agreement"] = float(np.mean(np.sign(rate1[pressed]) == a[pressed]))
        out["response_delay"] = float(np.mean(_response_delays(a, rate1, trace.dt)))
    else:
        out["agreement"] = math.nan
        out["response_delay"] = math.nan

    out["navigated"] = _navigated(out, has_target.any(), pressed.any())
    u = trace.torque
    out["rms_torque"] = float(np.sqrt(np.mean(u**2)))
    out["saturation"] = float(np.mean(np.abs(u) >= (1 - 1e-6) * trace.torque_limit))
    out["smoothness"] = float(np.std(np.diff(u))) if T >= 2 else 0.0
    return {name: out[name] for name in METRICS}


def _navigated(m: Mapping[str, float], has_target: bool, pressed: bool) -> float:
    """The ``navigated`` outcome of a surviving episode from its other metrics (0 or 1)."""
    if not m["held"]:
        return 0.0
    if has_target:
        return float(m["rms_tracking"] <= NAV_BOUND)  # NaN compares False
    if pressed:
        return float(m["agreement"] >= NAV_AGREEMENT)
    return 1.0


def _response_delays(command: np.ndarray, rate: np.ndarray, dt: float) -> list[float]:
    """Delay of each press (maximal run of one nonzero acting command), s."""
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


def _columns(
    episodes: Iterable[Mapping[str, float]], names: tuple[str, ...], who: str
) -> list[np.ndarray]:
    """The metrics ``names`` of the episodes as arrays; ValueError naming ``who`` on no
    episode or a missing metric."""
    rows = list(episodes)
    if not rows:
        raise ValueError(f"{who} needs at least one episode")
    try:
        return [np.array([float(r[n]) for r in rows]) for n in names]
    except KeyError as exc:
        raise ValueError(f"{who}: episode metrics lack {exc.args[0]!r}") from None


#: the envs' tasks (furuta_gym.ENV_IDS)
TASKS = ("hold", "nav", "swingup")


def protocol_criteria(task: Task = HOLD) -> tuple[str, ...]:
    """The names of the protocol's criteria for ``task`` (an env's task: hold, nav, swingup)."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid: {', '.join(TASKS)}")
    return SWINGUP_PROTOCOL_SCORE if task == SWINGUP else PROTOCOL_SCORE


def protocol_score(episodes: Iterable[Mapping[str, float]], task: Task = HOLD) -> tuple[float, ...]:
    """The scoring protocol's score of a policy on a set of episodes; lower is better.

    ``task`` ``"swingup"`` (FurutaSwingUp-v0) gives :func:`swingup_score`;
    the holding and navigation tasks share the score below.

    Compare two scores as tuples (lexicographically): fewer falls first, then
    more episodes navigated (held, and the disk followed the commands; on
    episodes without commands the same as held), then a smaller tracking
    error, then a smaller steady-state pendulum angle (protocol v3). The
    leaderboard of ``furuta compare`` applies the same criteria with confidence intervals
    (:mod:`experiments.protocol.stats`), and training selects its ``best/`` model
    with this function.

    Parameters
    ----------
    episodes : iterable of mapping
        Per-episode metrics, as returned by :func:`episode_metrics` (at least
        ``fell``, ``navigated``, ``rms_tracking``, ``steady_rms_theta2``).
    task : {"hold", "nav", "swingup"}
        The env's task (the first item of its ``furuta_gym.ENV_IDS`` entry).

    Returns
    -------
    (fall_rate, not_navigated_rate, rms_tracking, steady_rms_theta2) : tuple of float
        The fraction of episodes that fell and that were not navigated; the mean
        RMS tracking error over the surviving episodes with a target (deg;
        0 when no episode has a target, as on FurutaHold-v0; inf when every
        episode fell); the mean steady RMS θ2 (deg, falls counted at θ2_lim).

    Raises
    ------
    ValueError
        On no episodes, or a missing metric.
    """
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; valid: {', '.join(TASKS)}")
    if task == SWINGUP:
        return swingup_score(episodes)
    fell, navigated, track, steady = _columns(
        episodes, ("fell", "navigated", "rms_tracking", "steady_rms_theta2"), "protocol_score"
    )
    if np.all(fell > 0):
        tracking = math.inf
    else:
        finite = track[(fell == 0) & np.isfinite(track)]
        tracking = float(np.mean(finite)) if finite.size else 0.0
    finite_steady = steady[np.isfinite(steady)]
    return (
        float(np.mean(fell)),
        float(np.mean(1.0 - navigated)),
        tracking,
        float(np.mean(finite_steady)) if finite_steady.size else math.inf,
    )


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
RANGES.update({name: (0.0, 1.0 if name == "swung_up" else math.inf) for name in SWINGUP_METRICS})
# A fall (the cable, or divergence) never improves a metric: swung_up is 0 after one, and the
# others have no worst value, so they are reported over surviving episodes only.
SURVIVOR_METRICS = SURVIVOR_METRICS | {"time_to_upright", "max_theta1", "work"}
#: the criteria of :func:`swingup_score`, in order
SWINGUP_PROTOCOL_SCORE = ("not_swung_up_rate", "fall_rate", "time_to_upright", "work")


def swingup_score(episodes: Iterable[Mapping[str, float]]) -> tuple[float, float, float, float]:
    """The swing-up task's protocol score of a policy on a set of episodes; lower is better.

    Compare as tuples: more episodes swung up first (:data:`SWINGUP_METRICS`'
    ``swung_up``: upright within 1° by the deadline and held to the end), then
    fewer falls (the cable limit, or divergence), then a shorter time to
    upright, then less work. A fall is never swung up, so it cannot help.

    Parameters
    ----------
    episodes : iterable of mapping
        Per-episode metrics (at least ``swung_up``, ``fell``, ``time_to_upright``, ``work``).

    Returns
    -------
    (not_swung_up_rate, fall_rate, time_to_upright, work) : tuple of float
        The fractions of episodes not swung up and fallen; the mean time to
        upright over the episodes swung up (s; inf when none is); the mean
        work over the surviving episodes (J; inf when every episode fell).

    Raises
    ------
    ValueError
        On no episodes, or a missing metric.
    """
    up, fell, t_up, work = _columns(
        episodes, ("swung_up", "fell", "time_to_upright", "work"), "swingup_score"
    )
    times = t_up[(up > 0) & np.isfinite(t_up)]
    works = work[(fell == 0) & np.isfinite(work)]
    return (
        float(np.mean(1.0 - up)),
        float(np.mean(fell)),
        float(np.mean(times)) if times.size else math.inf,
        float(np.mean(works)) if works.size else math.inf,
    )


def _wrap(theta: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-π, π), rad (as :func:`furuta_gym.batch.wrap_angle`)."""
    return theta - 2.0 * np.pi * np.floor((theta + np.pi) / (2.0 * np.pi))


def swingup_metrics(trace: EpisodeTrace, deadline: float = SWINGUP_DEADLINE) -> dict[str, float]:
    """``swung_up``, ``time_to_upright``, ``max_theta1`` and ``work`` of one episode.

    See the module docstring for the formulas.

    Parameters
    ----------
    trace : EpisodeTrace
    deadline : float
        Latest time to upright that counts as a swing-up, s (default 8 s of
        FurutaSwingUp-v0's 10).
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
