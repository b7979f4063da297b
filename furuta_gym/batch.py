"""N Furuta plants, their sensors and their command sources, stepped in one compiled call.

:class:`FurutaBatch` is the engine under every environment: the single
:class:`furuta_gym.envs.FurutaEnv` is a batch of one, and
:class:`furuta_gym.vector.FurutaVectorEnv` a batch of N. One control step of
one plant, all inside :func:`_step_kernel`:

1. the action is clipped to [-1, 1] and scaled to the torque limit; optional
   torque noise is added and the torque clipped again (the amplifier
   saturates);
2. the coil switches follow the command of the observation just returned;
3. ``substeps`` RK4 steps of :func:`furuta_gym.dynamics.rk4_step` integrate
   the plant, with the magnets' torque (:func:`furuta_gym.commands.magnet_torque`)
   re-evaluated on every substep;
4. a non-finite state is rolled back and flagged ``diverged`` (it terminates
   the episode; no NaN leaves the kernel);
5. the command source advances to the new time (schedule, or the operator's
   decision on what it saw ``reaction_delay`` ago);
6. the encoders read the new angles (noise, quantization, delay) and the
   velocity filter updates;
7. reward and termination are computed and the observation is written.

The swing-up task (``cfg[G_SWINGUP]``) changes three things in that step: the
coils are switched off while the wrapped |θ2| is not below ``theta2_limit``,
the reward and termination are those of FurutaSwingUp-v0, and the
observation carries the wrapped θ2 and its sine and cosine.

Randomness is never drawn inside the kernel: parameters, initial state,
command schedules and noise are drawn in Python from each environment's own
``np_random`` (at reset, and when a noise tape of ``NOISE_TAPE`` steps runs
out), so the same seed gives the same episode bit for bit whatever the
batch size.

Speed
-----
The integration dominates a step: ten RK4 substeps, four evaluations of
the equations of motion each, a sine and a cosine per evaluation. So the
kernel keeps everything else out of the substep loop: each env's
coefficients and magnet constants are unpacked once per step into tuples of
floats (an array row passed to the inlined functions would be
reference-counted at every call), the magnets' sine is shared with the first
RK4 stage (the compiler merges the two), and ``error_model="numpy"`` drops
the division-by-zero checks. A step of the whole pipeline costs about 1.2
times the bare ten substeps (``furuta bench``). Resets draw their random
numbers in Python, env by env, then finish in one compiled call for all the
envs that reset together (:meth:`FurutaBatch.reset_envs`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numba as nb
import numpy as np

from furuta_gym.commands import (
    M_DECAY_FULL,
    M_DECAY_HALF,
    M_MGL,
    advance_schedule,
    draw_schedule,
    magnet_coefficients,
    magnet_torque,
    operator_press,
    uniform,
    unpack_magnets,
)
from furuta_gym.config import FurutaConfig
from furuta_gym.dynamics import coefficients, rk4_step, unpack_coefficients
from furuta_gym.sensors import quantize
from furuta_gym.tasks import SWINGUP

__all__ = [
    "INFO_KEYS",
    "NOISE_TAPE",
    "OBS_RATE_BOUND",
    "OBS_SIZE",
    "OBS_THETA1_BOUND",
    "SWINGUP_OBS_SIZE",
    "FurutaBatch",
    "wrap_angle",
]

OBS_SIZE = 5  # [θ1, θ2, θ̇1, θ̇2, command]
SWINGUP_OBS_SIZE = 7  # [θ1, wrapped θ2, θ̇1, θ̇2, command, sin θ2, cos θ2]
OBS_THETA1_BOUND = 1.0e4  # rad (1600 turns)
OBS_RATE_BOUND = 1.0e3  # rad/s (the disk's friction-limited top speed is ~140 rad/s)
NOISE_TAPE = 256  # steps of noise drawn at a time
_COIL_FLOOR = 1e-12  # coil currents below this are set to 0 (no denormals)

# Global configuration vector `cfg`.
G_DT = 0
G_SUBSTEPS = 1
G_H = 2
G_TLIM = 3
G_TNOISE = 4
G_TH2LIM = 5
G_QUANTUM = 6
G_FILTER = 7
G_SIG1 = 8
G_SIG2 = 9
G_NOISE_ON = 10
G_DELAY = 11
G_MODE = 12
G_DEADBAND = 13
G_OP_DELAY = 14
G_MIN_PRESS = 15
G_PRIVILEGED = 16
G_W_TH2 = 17
G_W_RATE = 18
G_W_EFFORT = 19
G_W_TRACK = 20
G_RATE_SCALE = 21
G_TRACK_SCALE = 22
G_SWINGUP = 23  # 1.0: the swing-up task (wrapped θ2 and sin/cos in obs, gated coils, reward)
G_TH1LIM = 24  # disk-angle (cable) limit, rad (inf: none)
N_CFG = 25

MODE_FIXED = 0  # "none" and "manual": the command only changes from outside
MODE_SCHEDULE = 1  # "pulses", "telegraph"
MODE_OPERATOR = 2

# Per-env float state `fs`.
F_TIME = 0  # s since reset
F_CMD = 1  # switch state c ∈ {-1, 0, 1}
F_TARGET = 2  # operator's target θ1, rad (NaN: no target)
F_HELD = 3  # s since the operator last changed the switches
F_IL = 4  # left coil current (normalized)
F_IR = 5  # right coil current
F_Y1 = 6  # delayed θ1 reading, rad
F_Y2 = 7  # delayed θ2 reading, rad
F_V1 = 8  # θ̇1 estimate, rad/s
F_V2 = 9  # θ̇2 estimate, rad/s
F_T1 = 10  # motor torque applied in the last step, N·m
F_TMAG = 11  # magnets' torque on the pendulum at the end of the step, N·m
F_TEXT = 12  # extra pendulum torque for the next step only (a nudge), N·m
F_W = 13  # the magnets' equivalent tilt w = F_TMAG / (m g l_cg), rad
F_REWARD = 14  # reward of the last step
F_TERMINATED = 15  # 1.0 if the last step terminated the episode
F_DIVERGED = 16  # 1.0 if the last step produced a non-finite state (rolled back)
N_FS = 17

# Per-env sensor and actuator settings `sens` (fixed options, or drawn at reset from
# ``sensor_ranges``).
S_SIG1 = 0  # std of the θ1 reading noise, rad
S_SIG2 = 1  # std of the θ2 reading noise, rad
S_TNOISE = 2  # std of the torque noise, N·m
S_DELAY = 3  # measurement delay, control steps
S_TLIM = 4  # torque at action ±1, N·m (torque_limit, or drawn from torque_limit_range)
N_SENS = 5

# Per-env integer state `ist`.
I_STEP = 0  # control steps since reset
I_PTR = 1  # next schedule event
I_NEV = 2  # number of schedule events
I_RING = 3  # ring buffer write position
I_NOISE = 4  # next row of the noise tape
I_SKIP = 5  # 1: the next step leaves this env alone (it is being reset)
N_IS = 6

_MODES = {"none": MODE_FIXED, "manual": MODE_FIXED, "pulses": MODE_SCHEDULE}
_MODES |= {"telegraph": MODE_SCHEDULE, "operator": MODE_OPERATOR}


@nb.njit(cache=True, inline="always")
def _sense_and_command(i, first, cfg, sens, x, fs, ist, sched, ring, noise):
    """Steps 5-6 for env ``i`` at time fs[i, F_TIME]; ``first`` is the reset call."""
    t = fs[i, F_TIME]
    mode = int(cfg[G_MODE])
    if mode == MODE_SCHEDULE:
        ptr, value = advance_schedule(sched[i], ist[i, I_NEV], ist[i, I_PTR], t, fs[i, F_CMD])
        ist[i, I_PTR] = ptr
        fs[i, F_CMD] = value
    elif mode == MODE_OPERATOR:
        ptr, value = advance_schedule(sched[i], ist[i, I_NEV], ist[i, I_PTR], t, fs[i, F_TARGET])
        ist[i, I_PTR] = ptr
        fs[i, F_TARGET] = value

    th1 = x[i, 0]
    n1 = 0.0
    n2 = 0.0
    if cfg[G_NOISE_ON] > 0.0:
        k = ist[i, I_NOISE]
        n1 = sens[i, S_SIG1] * noise[i, k, 0]
        n2 = sens[i, S_SIG2] * noise[i, k, 1]
    q = cfg[G_QUANTUM]
    y1 = quantize(th1 + n1, q)
    y2 = quantize(x[i, 2] + n2, q)
    err = fs[i, F_TARGET] - th1

    size = ring.shape[1]
    if first:
        pos = 0
        for r in range(size):
            ring[i, r, 0] = y1
            ring[i, r, 1] = y2
            ring[i, r, 2] = err
    else:
        pos = (ist[i, I_RING] + 1) % size
        ring[i, pos, 0] = y1
        ring[i, pos, 1] = y2
        ring[i, pos, 2] = err
    ist[i, I_RING] = pos

    j = (pos - int(sens[i, S_DELAY])) % size
    m1 = ring[i, j, 0]
    m2 = ring[i, j, 1]
    if first:
        fs[i, F_V1] = 0.0
        fs[i, F_V2] = 0.0
    else:
        a = cfg[G_FILTER]
        gain = (1.0 - a) / cfg[G_DT]
        fs[i, F_V1] = a * fs[i, F_V1] + gain * (m1 - fs[i, F_Y1])
        fs[i, F_V2] = a * fs[i, F_V2] + gain * (m2 - fs[i, F_Y2])
    fs[i, F_Y1] = m1
    fs[i, F_Y2] = m2

    if mode == MODE_OPERATOR:
        seen = ring[i, (pos - int(cfg[G_OP_DELAY])) % size, 2]
        pressed = fs[i, F_CMD]
        new = operator_press(seen, pressed, fs[i, F_HELD], cfg[G_DEADBAND], cfg[G_MIN_PRESS])
        if new != pressed:
            fs[i, F_CMD] = new
            fs[i, F_HELD] = 0.0


@nb.njit(cache=True, inline="always")
def wrap_angle(theta):
    """``theta`` wrapped to [-π, π) (rad); continuous except at the wrap itself."""
    return theta - 2.0 * math.pi * math.floor((theta + math.pi) / (2.0 * math.pi))


@nb.njit(cache=True, inline="always")
def _clip(v, bound):
    return min(max(v, -bound), bound)


@nb.njit(cache=True, inline="always")
def _write_obs(i, cfg, x, fs, obs):
    """Observation of env ``i``, clipped to the bounds of the observation space."""
    if cfg[G_PRIVILEGED] > 0.0:
        th1, th2, v1, v2 = x[i, 0], x[i, 2], x[i, 1], x[i, 3]
    else:
        th1, th2, v1, v2 = fs[i, F_Y1], fs[i, F_Y2], fs[i, F_V1], fs[i, F_V2]
    obs[i, 0] = _clip(th1, OBS_THETA1_BOUND)
    obs[i, 2] = _clip(v1, OBS_RATE_BOUND)
    obs[i, 3] = _clip(v2, OBS_RATE_BOUND)
    obs[i, 4] = fs[i, F_CMD]
    if cfg[G_SWINGUP] > 0.0:
        # The encoder counts on past ±π (the velocity filter sees no jump); the observation
        # wraps the reading and adds its sine and cosine, continuous across ±π.
        obs[i, 1] = wrap_angle(th2)
        obs[i, 5] = math.sin(th2)
        obs[i, 6] = math.cos(th2)
    else:
        obs[i, 1] = _clip(th2, math.pi)


@nb.njit(cache=True, error_model="numpy")
def _reset_kernel(rows, n_events, cfg, sens, coef, mag, x, fs, ist, sched, ring, noise, obs):
    """Finish the reset of envs ``rows`` (their x, coef, mag, sched and noise rows already
    hold the drawn values; ``n_events[k]`` is the schedule length of env ``rows[k]``)."""
    for k in range(rows.shape[0]):
        i = rows[k]
        fs[i, :] = 0.0
        fs[i, F_TARGET] = math.nan
        fs[i, F_HELD] = math.inf
        ist[i, :] = 0
        ist[i, I_NEV] = n_events[k]
        fs[i, F_TMAG] = magnet_torque(mag[i], x[i, 2], fs[i, F_IL], fs[i, F_IR])
        fs[i, F_W] = fs[i, F_TMAG] / mag[i, M_MGL]
        _sense_and_command(i, True, cfg, sens, x, fs, ist, sched, ring, noise)
        if cfg[G_NOISE_ON] > 0.0:
            ist[i, I_NOISE] += 1
        _write_obs(i, cfg, x, fs, obs)


@nb.njit(cache=True, error_model="numpy")
def _step_kernel(cfg, sens, coef, mag, x, fs, ist, sched, ring, noise, action, obs):
    """One control step of every env (but those flagged I_SKIP).

    Returns how many noise tapes ran out."""
    n_sub = int(cfg[G_SUBSTEPS])
    h = cfg[G_H]
    dt = cfg[G_DT]
    th2_lim = cfg[G_TH2LIM]
    th1_lim = cfg[G_TH1LIM]
    swingup = cfg[G_SWINGUP] > 0.0
    noise_on = cfg[G_NOISE_ON] > 0.0
    tape = noise.shape[1]
    exhausted = 0
    for i in range(x.shape[0]):
        if ist[i, I_SKIP]:
            continue
        u = action[i]
        if u > 1.0:
            u = 1.0
        elif u < -1.0:
            u = -1.0
        tlim = sens[i, S_TLIM]  # cfg[G_TLIM], or this episode's draw (torque_limit_range)
        T1 = u * tlim
        if noise_on:
            T1 += sens[i, S_TNOISE] * noise[i, ist[i, I_NOISE], 2]
            T1 = min(max(T1, -tlim), tlim)

        cmd = fs[i, F_CMD]
        s_left = 1.0 if cmd < 0.0 else 0.0
        s_right = 1.0 if cmd > 0.0 else 0.0
        if swingup and abs(wrap_angle(x[i, 2])) >= th2_lim:
            # The coils sit beside the upright pendulum: off while it is not up.
            s_left = 0.0
            s_right = 0.0
        i_left = fs[i, F_IL]
        i_right = fs[i, F_IR]
        coef_i = unpack_coefficients(coef[i])
        mag_i = unpack_magnets(mag[i])
        half = mag_i[M_DECAY_HALF]
        full = mag_i[M_DECAY_FULL]
        extra = fs[i, F_TEXT]
        th1, dth1, th2, dth2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        for _ in range(n_sub):
            T2 = extra + magnet_torque(
                mag_i, th2, s_left + (i_left - s_left) * half, s_right + (i_right - s_right) * half
            )
            th1, dth1, th2, dth2 = rk4_step(coef_i, th1, dth1, th2, dth2, T1, T2, h)
            i_left = s_left + (i_left - s_left) * full
            i_right = s_right + (i_right - s_right) * full
        if i_left < _COIL_FLOOR:
            i_left = 0.0
        if i_right < _COIL_FLOOR:
            i_right = 0.0

        diverged = not (
            math.isfinite(th1)
            and math.isfinite(dth1)
            and math.isfinite(th2)
            and math.isfinite(dth2)
        )
        if diverged:
            th1, dth1, th2, dth2 = x[i, 0], x[i, 1], x[i, 2], x[i, 3]
        else:
            x[i, 0] = th1
            x[i, 1] = dth1
            x[i, 2] = th2
            x[i, 3] = dth2
        fs[i, F_DIVERGED] = 1.0 if diverged else 0.0
        fs[i, F_IL] = i_left
        fs[i, F_IR] = i_right
        fs[i, F_TEXT] = 0.0
        fs[i, F_T1] = T1
        fs[i, F_TMAG] = magnet_torque(mag_i, th2, i_left, i_right)
        fs[i, F_W] = fs[i, F_TMAG] / mag_i[M_MGL]
        step = ist[i, I_STEP] + 1
        ist[i, I_STEP] = step
        fs[i, F_TIME] = step * dt
        fs[i, F_HELD] += dt

        if noise_on:
            ist[i, I_NOISE] += 1
        _sense_and_command(i, False, cfg, sens, x, fs, ist, sched, ring, noise)
        if noise_on and ist[i, I_NOISE] >= tape - 1:
            exhausted += 1

        rate = dth1 / cfg[G_RATE_SCALE]
        effort = T1 / tlim
        target = fs[i, F_TARGET]
        if swingup:
            # The height, times the complement of the penalties (FurutaSwingUpEnv's Rewards).
            penalty = cfg[G_W_RATE] * min(1.0, rate * rate) + cfg[G_W_EFFORT] * effort * effort
            if target == target:  # not NaN: the source has a target
                track = (th1 - target) / cfg[G_TRACK_SCALE]
                penalty += cfg[G_W_TRACK] * min(1.0, track * track)
            r = (1.0 - cfg[G_W_TH2] * 0.5 * (1.0 - math.cos(th2))) * (1.0 - penalty)
            ended = diverged or abs(th1) > th1_lim
        else:
            e2 = th2 / th2_lim
            r = 1.0 - cfg[G_W_TH2] * min(1.0, e2 * e2)
            r -= cfg[G_W_RATE] * min(1.0, rate * rate)
            r -= cfg[G_W_EFFORT] * effort * effort
            if target == target:  # not NaN: the source has a target
                track = (th1 - target) / cfg[G_TRACK_SCALE]
                r -= cfg[G_W_TRACK] * min(1.0, track * track)
            ended = diverged or abs(th2) > th2_lim or abs(th1) > th1_lim
        # never negative: a fall must not pay; a diverged step (the state rolled back) is a
        # fall too, and pays what a fall pays: nothing
        fs[i, F_REWARD] = 0.0 if diverged else max(r, 0.0)
        fs[i, F_TERMINATED] = 1.0 if ended else 0.0
        _write_obs(i, cfg, x, fs, obs)
    return exhausted


def _info_dict(state: np.ndarray, f: list[float]) -> dict:
    return {
        "state": state,
        "w": f[F_W],
        "pendulum_torque": f[F_TMAG],
        "command": f[F_CMD],
        "target": f[F_TARGET] if f[F_TARGET] == f[F_TARGET] else None,
        "torque": f[F_T1],
        "time": f[F_TIME],
        "diverged": f[F_DIVERGED] > 0.0,
    }


#: Keys of the info dicts.
INFO_KEYS = ("state", "w", "pendulum_torque", "command", "target", "torque", "time", "diverged")


class FurutaBatch:
    """State of ``num_envs`` plants under one :class:`FurutaConfig`, and its kernels.

    Attributes are the kernel's arrays, one row per environment: ``x`` (true
    state), ``obs`` (float32 observations), ``reward``, ``terminated``.
    """

    def __init__(self, config: FurutaConfig, num_envs: int) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.config = config
        self.num_envs = n = int(num_envs)
        sensors = config.sensors
        op = config.command_options if config.commands == "operator" else None
        op_delay = round(op.reaction_delay * config.control_hz) if op is not None else 0
        ring_size = max(config.max_delay, op_delay) + 1

        cfg = np.zeros(N_CFG)
        cfg[G_DT] = config.dt
        cfg[G_SUBSTEPS] = config.substeps
        cfg[G_H] = config.dt / config.substeps
        cfg[G_TLIM] = config.torque_limit
        cfg[G_TNOISE] = config.torque_noise_std
        cfg[G_TH2LIM] = config.theta2_limit
        cfg[G_QUANTUM] = sensors.quantum
        cfg[G_FILTER] = sensors.filter_pole(config.dt)
        cfg[G_SIG1], cfg[G_SIG2] = sensors.noise_std
        cfg[G_NOISE_ON] = 1.0 if config.has_noise else 0.0
        cfg[G_DELAY] = sensors.delay
        assert config.commands is not None  # FurutaConfig resolves None to the task's default
        cfg[G_MODE] = _MODES[config.commands]
        if op is not None:
            cfg[G_DEADBAND] = op.deadband
            cfg[G_OP_DELAY] = op_delay
            cfg[G_MIN_PRESS] = op.min_press
        cfg[G_PRIVILEGED] = 1.0 if sensors.privileged else 0.0
        w = config.reward_weights
        cfg[G_W_TH2], cfg[G_W_RATE], cfg[G_W_EFFORT] = w.theta2, w.rate, w.effort
        cfg[G_W_TRACK], cfg[G_RATE_SCALE], cfg[G_TRACK_SCALE] = w.track, w.rate_scale, w.track_scale
        swingup = config.task == SWINGUP
        cfg[G_SWINGUP] = 1.0 if swingup else 0.0
        cfg[G_TH1LIM] = config.theta1_limit
        self.cfg = cfg

        self._nominal_coef = coefficients(config.params)
        self._nominal_mag = magnet_coefficients(config.mdc, config.params, cfg[G_H])
        self.coef = np.tile(self._nominal_coef, (n, 1))
        self.mag = np.tile(self._nominal_mag, (n, 1))
        self.x = np.zeros((n, 4))
        self.fs = np.zeros((n, N_FS))
        self.ist = np.zeros((n, N_IS), dtype=np.int64)
        self.sched = np.zeros((n, 1, 2))
        self.ring = np.zeros((n, ring_size, 3))
        self.sens = np.zeros((n, N_SENS))
        self.sens[:] = (cfg[G_SIG1], cfg[G_SIG2], cfg[G_TNOISE], cfg[G_DELAY], cfg[G_TLIM])
        self._noise_on = config.has_noise
        tape = NOISE_TAPE if self._noise_on else 1
        self.noise = np.zeros((n, tape, 3))
        self.obs = np.zeros((n, SWINGUP_OBS_SIZE if swingup else OBS_SIZE), dtype=np.float32)

    # ----------------------------------------------------------------- reset
    def reset_env(self, i: int, rng: np.random.Generator, state: np.ndarray | None = None) -> None:
        """Reset env ``i``, drawing everything random from ``rng`` (see :meth:`reset_envs`)."""
        self.reset_envs([i], [rng], None if state is None else [state])

    def reset_envs(
        self,
        rows: Sequence[int] | np.ndarray,
        rngs: Sequence[np.random.Generator],
        states: Sequence[np.ndarray] | np.ndarray | None = None,
    ) -> None:
        """Reset envs ``rows``; env ``rows[k]`` draws from ``rngs[k]`` and starts from
        ``states[k]`` (true state [θ1, θ̇1, θ2, θ̇2], rad and rad/s) or from a random tilt.

        Each env draws in a fixed order: parameters (if ranged), sensor and
        actuator settings (if ranged), the torque limit (if ranged), initial tilt,
        command schedule, noise tape. The draws are made in Python, env by env
        (each has its own generator); the rest of the reset is one compiled call.
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if len(rngs) != len(rows) or (states is not None and len(states) != len(rows)):
            raise ValueError(f"reset_envs needs one generator (and state) per row ({len(rows)})")
        config = self.config
        schedule = self.cfg[G_MODE] != MODE_FIXED
        relative = config.commands == "operator"  # targets relative to the starting disk angle
        tilt = config.init_tilt
        hanging = math.pi if config.task == SWINGUP else 0.0  # θ2 at rest before the tilt
        n_events = np.zeros(len(rows), dtype=np.int64)
        for k, i in enumerate(rows.tolist()):
            rng = rngs[k]
            if config.randomized:
                params, mdc = config.draw_params(functools.partial(uniform, rng))
                self.coef[i] = coefficients(params)
                self.mag[i] = magnet_coefficients(mdc, params, self.cfg[G_H])
            if config.sensor_ranges:
                self.sens[i, :S_TLIM] = config.draw_sensors(rng)
            if config.torque_limit_range is not None:
                self.sens[i, S_TLIM] = uniform(rng, *config.torque_limit_range)
            if states is None:
                self.x[i] = (0.0, 0.0, hanging + uniform(rng, -tilt, tilt), 0.0)
            else:
                self.x[i] = states[k]
            if schedule:
                assert config.commands is not None  # resolved by FurutaConfig
                events = draw_schedule(config.commands, config.command_options, rng)
                if relative:
                    events[:, 1] += self.x[i, 0]
                if len(events) > self.sched.shape[1]:
                    grown = np.zeros((self.num_envs, len(events), 2))
                    grown[:, : self.sched.shape[1]] = self.sched
                    self.sched = grown
                self.sched[i, : len(events)] = events
                n_events[k] = len(events)
            if self._noise_on:
                self.noise[i] = rng.standard_normal((self.noise.shape[1], 3))
        _reset_kernel(
            rows,
            n_events,
            self.cfg,
            self.sens,
            self.coef,
            self.mag,
            self.x,
            self.fs,
            self.ist,
            self.sched,
            self.ring,
            self.noise,
            self.obs,
        )

    def refill_noise(self, i: int, rng: np.random.Generator) -> None:
        """Draw the next noise tape of env ``i`` (keeps the row in use as row 0)."""
        k = self.ist[i, I_NOISE]
        self.noise[i, 0] = self.noise[i, k]
        self.noise[i, 1:] = rng.standard_normal((self.noise.shape[1] - 1, 3))
        self.ist[i, I_NOISE] = 0

    # ------------------------------------------------------------------ step
    def step(self, action: np.ndarray) -> int:
        """Advance every env (but those marked by :meth:`set_skip`) one control step.

        ``action`` is a float64 array (num_envs,) of normalized torques. The
        results are in ``obs``, ``reward``, ``terminated`` and ``diverged``.
        Returns how many envs need :meth:`refill_noise` before the next step.
        """
        return _step_kernel(
            self.cfg,
            self.sens,
            self.coef,
            self.mag,
            self.x,
            self.fs,
            self.ist,
            self.sched,
            self.ring,
            self.noise,
            action,
            self.obs,
        )

    def set_skip(self, mask: np.ndarray | None) -> None:
        """Envs the next steps leave alone (``None``: none)."""
        self.ist[:, I_SKIP] = 0 if mask is None else mask

    def envs_needing_noise(self) -> np.ndarray:
        """Indices of the envs whose noise tape ran out."""
        return np.flatnonzero(self.ist[:, I_NOISE] >= self.noise.shape[1] - 1)

    # ------------------------------------------------------------------ info
    @property
    def time(self) -> np.ndarray:
        """Seconds since each env's reset."""
        return self.fs[:, F_TIME]

    @property
    def command(self) -> np.ndarray:
        """Switch state c ∈ {-1, 0, 1} now in force."""
        return self.fs[:, F_CMD]

    @property
    def target(self) -> np.ndarray:
        """The operator's target disk angle, rad (NaN when the source has none)."""
        return self.fs[:, F_TARGET]

    @property
    def torque(self) -> np.ndarray:
        """Motor torque applied during the last step, N·m."""
        return self.fs[:, F_T1]

    @property
    def pendulum_torque(self) -> np.ndarray:
        """The magnets' torque on the pendulum joint now, N·m."""
        return self.fs[:, F_TMAG]

    @property
    def w(self) -> np.ndarray:
        """The magnets' equivalent tilt w = T2 / (m g l_cg), rad (section 4.1)."""
        return self.fs[:, F_W]

    @property
    def reward(self) -> np.ndarray:
        """Reward of the last step (a copy)."""
        return self.fs[:, F_REWARD].copy()

    @property
    def terminated(self) -> np.ndarray:
        """Whether the last step ended the episode (a copy)."""
        return self.fs[:, F_TERMINATED] > 0.0

    @property
    def diverged(self) -> np.ndarray:
        """Whether the last step produced a non-finite state, rolled back (a copy)."""
        return self.fs[:, F_DIVERGED] > 0.0

    @property
    def steps(self) -> np.ndarray:
        """Control steps since each env's reset."""
        return self.ist[:, I_STEP]

    @property
    def coil_currents(self) -> np.ndarray:
        """Normalized (left, right) coil currents, shape (num_envs, 2)."""
        return self.fs[:, F_IL : F_IR + 1]

    def info(self, i: int, f: list[float] | None = None) -> dict:
        """The info dict of env ``i`` (see FurutaEnv's Info section); target None = no target.

        ``f`` is ``fs[i].tolist()`` if the caller already has it.
        """
        return _info_dict(self.x[i].copy(), self.fs[i].tolist() if f is None else f)

    def infos(self, rows: np.ndarray | None = None) -> list[dict]:
        """The info dicts of all envs (or of ``rows``), as :meth:`info` makes them."""
        if rows is None:
            states, fs = self.x.copy(), self.fs.tolist()
        else:
            states, fs = self.x[rows], self.fs[rows].tolist()
        return [_info_dict(s, f) for s, f in zip(states, fs, strict=True)]

    def set_command(self, i: int | slice, command: float | np.ndarray) -> None:
        """Set the switches of env(s) ``i`` from outside (for commands="manual")."""
        self.fs[i, F_CMD] = command

    def add_pendulum_torque(self, i: int, torque: float) -> None:
        """Add a torque (N·m) on env ``i``'s pendulum during the next step only (a nudge)."""
        self.fs[i, F_TEXT] += torque
