"""The session behind ``furuta play``: the keys, the real-time loop, recording and replay.

Pieces, from the inside out:

* :class:`PlaySession` holds one environment (commands="manual", no time
  limit), the loaded policies, the disturbance observer (17) and the record.
  Its inputs are the switches, a nudge, a reset and a policy switch; every
  control step appends one row to the record.
* An input source drives it: :class:`Controls` (the keyboard) or
  :class:`ReplayInput` (a record). Both see keys as :class:`KeyEvent`, which
  :func:`translate` makes from pygame events and :class:`KeyScript` from a
  script such as ``"right@0.5:2.5 left@3:4 space@5 2@6 q@9"``.
* :func:`run_loop` is the loop. Each frame it takes the events, ticks the
  clock (``pygame.time.Clock`` for the window, :class:`FixedClock` without
  one), adds the elapsed time times ``speed`` to a budget of simulated time,
  runs as many control steps as the budget holds and draws one frame. So the
  simulation runs at the env's control rate in real time whatever the frame
  rate; when a frame would need more than 0.1 s of catching up, the debt is
  dropped and the loop says that it cannot keep up.

Keys (held arrows are the MDC switches):

====================  =====================================================
left / right arrow    SW1 / SW2 while held (c = -1 / +1); a tap lasts a frame
space                 nudge: an impulse on the pendulum toward +θ2
shift+space           nudge toward -θ2
r                     reset (a new episode)
1 ... 9               switch to that policy; its memory starts afresh
q, Escape             quit (closing the window too)
====================  =====================================================

Record (``--record FILE.npz`` or ``FILE.csv``): one row per control step,
with the inputs of the step (``reset``: the env was reset just before it;
``command``; ``nudge``, the torque in N·m added on the pendulum during it;
``policy``, the index of the policy in force; ``action``) and what followed
(``state`` [θ1, θ̇1, θ2, θ̇2], ``time``, ``torque``, ``w``, ``w_hat`` (ŵ1, ŵ3),
``terminated``), plus the metadata that rebuilds the session (env id and
options, seed, policies, nudge impulse). Replaying it resets with the same
seed and applies the same inputs step by step, so the states come out bit for
bit the same; :class:`ReplayInput` checks that they do.
"""

from __future__ import annotations

import ast
import csv
import io
import json
import math
import sys
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np

if TYPE_CHECKING:
    from furuta_gym.envs import FurutaEnv

__all__ = [
    "KEYS",
    "MAX_SESSION_SECONDS",
    "NUDGE_IMPULSE",
    "Controls",
    "FixedClock",
    "KeyEvent",
    "KeyScript",
    "LoopStats",
    "PlaySession",
    "RecordError",
    "Recording",
    "ReplayInput",
    "run_loop",
    "translate",
]

#: Default nudge: an angular impulse on the pendulum, N·m·s (0.2 N·m for 10 ms). Under the
#: H∞ controller it tips the pendulum by about 2.5° and the disk swings about 50°.
NUDGE_IMPULSE = 0.002
#: Key names of KeyEvent and KeyScript.
KEYS = ("left", "right", "space", "shift+space", "r", "q", *"123456789")
MAX_POLICIES = 9
#: Longest session, simulated s (an hour: 360 000 rows of the record, about 150 MB); the
#: loop ends there, and ``--duration`` may not ask for more.
MAX_SESSION_SECONDS = 3600.0
MAX_CATCH_UP = 0.1  # s of real time one frame may catch up before the debt is dropped
MESSAGE_TIME = 2.0  # s (simulated) that a message stays on screen
FORMAT = "furuta-play"
VERSION = 1

Colour = tuple[int, int, int]
WARN: Colour = (200, 30, 30)
DIM: Colour = (110, 110, 118)


class RecordError(ValueError):
    """A record file that cannot be read or replayed."""


# ----------------------------------------------------------------------------- keys
@dataclass(frozen=True)
class KeyEvent:
    """A key going down or up. ``key`` is one of :data:`KEYS`, or "quit" (the window
    was closed) or "focus" (the window lost the keyboard: held keys are released)."""

    key: str
    down: bool = True


def translate(event: Any, pg: Any) -> KeyEvent | None:
    """The :class:`KeyEvent` of a pygame event (None for events that do not matter)."""
    if event.type == pg.QUIT:
        return KeyEvent("quit")
    if event.type == getattr(pg, "WINDOWFOCUSLOST", None):
        return KeyEvent("focus", False)
    if event.type not in (pg.KEYDOWN, pg.KEYUP):
        return None
    down = event.type == pg.KEYDOWN
    k = event.key
    names = {pg.K_LEFT: "left", pg.K_RIGHT: "right", pg.K_r: "r", pg.K_q: "q", pg.K_ESCAPE: "q"}
    if k in names:
        return KeyEvent(names[k], down)
    if k == pg.K_SPACE:
        shift = bool(getattr(event, "mod", 0) & pg.KMOD_SHIFT)
        return KeyEvent("shift+space" if shift else "space", down)
    for n in range(1, 10):
        if k in (getattr(pg, f"K_{n}"), getattr(pg, f"K_KP{n}")):
            return KeyEvent(str(n), down)
    return None


def to_pygame(event: KeyEvent, pg: Any) -> Any:
    """A pygame KEYDOWN/KEYUP event for a :class:`KeyEvent` of :data:`KEYS`."""
    name, mod = event.key, 0
    if name == "shift+space":
        name, mod = "space", pg.KMOD_LSHIFT
    key = {"left": pg.K_LEFT, "right": pg.K_RIGHT, "space": pg.K_SPACE}.get(name)
    if key is None:
        key = getattr(pg, f"K_{name}")
    kind = pg.KEYDOWN if event.down else pg.KEYUP
    return pg.event.Event(kind, key=key, mod=mod, unicode="", scancode=0)


class KeyScript:
    """Keys pressed at given simulated times, for tests, demos and screenshots.

    ``spec`` is a list of ``KEY@T`` (a tap at T s) or ``KEY@T1:T2`` (held from
    T1 to T2), separated by spaces or commas, KEY one of :data:`KEYS`; times
    count simulated seconds since the session started (across resets).
    """

    def __init__(self, spec: str) -> None:
        events: list[tuple[float, int, KeyEvent]] = []
        for n, token in enumerate(spec.replace(",", " ").split()):
            name, sep, when = token.partition("@")
            if not sep or name not in KEYS:
                raise ValueError(
                    f"bad key {token!r}: expected KEY@T or KEY@T1:T2 with KEY in {', '.join(KEYS)}"
                )
            start, colon, end = when.partition(":")
            try:
                t1 = float(start)
                t2 = float(end) if colon else t1
            except ValueError:
                raise ValueError(f"bad time in {token!r}") from None
            if not (math.isfinite(t1) and math.isfinite(t2) and 0 <= t1 <= t2):
                raise ValueError(f"bad times in {token!r}: need 0 <= T1 <= T2")
            events.append((t1, 2 * n, KeyEvent(name, True)))
            events.append((t2, 2 * n + 1, KeyEvent(name, False)))
        events.sort(key=lambda e: (e[0], e[1]))
        self._events = deque((t, ev) for t, _, ev in events)
        self.end = max((t for t, _ in self._events), default=0.0)

    def due(self, now: float) -> list[KeyEvent]:
        """The events at or before ``now`` (s) not yet given out."""
        out = []
        while self._events and self._events[0][0] <= now + 1e-9:
            out.append(self._events.popleft()[1])
        return out

    def __len__(self) -> int:
        return len(self._events)


# --------------------------------------------------------------------------- record
#: Per-step columns of a record: name -> (dtype, columns in CSV).
_ARRAYS: dict[str, tuple[str, tuple[str, ...]]] = {
    "reset": ("bool", ("reset",)),
    "command": ("int8", ("command",)),
    "nudge": ("float64", ("nudge",)),
    "policy": ("int8", ("policy",)),
    "action": ("float32", ("action",)),
    "state": ("float64", ("theta1", "dtheta1", "theta2", "dtheta2")),
    "time": ("float64", ("time",)),
    "torque": ("float64", ("torque",)),
    "w": ("float64", ("w",)),
    "w_hat": ("float64", ("w_hat1", "w_hat3")),
    "terminated": ("bool", ("terminated",)),
}
_META_KEYS = ("env_id", "env_kwargs", "seed", "policies", "nudge_impulse")


@dataclass
class Recording:
    """A played session: metadata and one row per control step (see the module's docstring).

    ``meta`` holds ``env_id``, ``env_kwargs`` (a dict of Python literals), ``seed``,
    ``policies`` (names) and ``nudge_impulse``; ``arrays`` the per-step arrays.
    """

    meta: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.arrays["reset"]) if self.arrays else 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    @classmethod
    def from_rows(cls, meta: dict[str, Any], rows: Sequence[tuple]) -> Recording:
        """Build from :class:`PlaySession` rows (the columns of :data:`_ARRAYS`, flattened)."""
        width = sum(len(cols) for _, cols in _ARRAYS.values())
        table = np.array(rows, dtype=np.float64).reshape(len(rows), width)
        arrays, col = {}, 0
        for name, (dtype, cols) in _ARRAYS.items():
            part = table[:, col : col + len(cols)]
            arrays[name] = (part if len(cols) > 1 else part[:, 0]).astype(dtype)
            col += len(cols)
        return cls(dict(meta), arrays)

    # ---------------------------------------------------------------- write
    def _meta_json(self) -> str:
        meta = {"format": FORMAT, "version": VERSION, **self.meta}
        meta["env_kwargs"] = repr(self.meta["env_kwargs"])
        return json.dumps(meta, allow_nan=False)

    def save(self, path: str | Path) -> Path:
        """Write the record atomically, as CSV if ``path`` ends with .csv, else npz."""
        from furuta_gym.runinfo import atomic_open, atomic_write

        path = Path(path)
        if path.suffix.lower() == ".csv":
            return atomic_write(path, self.to_csv())
        # (Any-valued for numpy's stubs, where ** could also fill allow_pickle)
        arrays: dict[str, Any] = self.arrays
        with atomic_open(path, "wb") as f:
            np.savez_compressed(f, meta=np.array(self._meta_json()), **arrays)
        return path

    def to_csv(self) -> str:
        """The record as CSV text: a ``# furuta-play {metadata}`` line, a header, the rows."""
        out = io.StringIO()
        out.write(f"# {FORMAT} {self._meta_json()}\n")
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow([c for _, cols in _ARRAYS.values() for c in cols])
        columns: list[list[Any]] = []
        for name, (dtype, cols) in _ARRAYS.items():
            a = self.arrays[name].reshape(len(self), len(cols))
            if dtype in ("bool", "int8"):
                columns.append(a.astype(np.int64).tolist())
            else:  # repr of the float64 value: exact when read back
                columns.append(a.astype(np.float64).tolist())
        for k in range(len(self)):
            writer.writerow([repr(v) for c in columns for v in c[k]])
        return out.getvalue()

    # ----------------------------------------------------------------- read
    @classmethod
    def load(cls, path: str | Path) -> Recording:
        """Read a record written by :meth:`save`; raises :class:`RecordError` with the reason."""
        path = Path(path)
        if not path.is_file():
            raise RecordError(f"{path}: no such file")
        try:
            with path.open("rb") as f:
                head = f.read(64)
        except OSError as exc:
            raise RecordError(f"{path}: cannot read it: {exc.strerror or exc}") from None
        if head.startswith(f"# {FORMAT} ".encode()):
            rec = cls._load_csv(path)
        elif head.startswith(b"PK"):
            rec = cls._load_npz(path)
        else:
            raise RecordError(f"{path}: not a furuta play record (neither its npz nor its CSV)")
        rec._validate(path)
        return rec

    @classmethod
    def _load_npz(cls, path: Path) -> Recording:
        try:
            with np.load(path, allow_pickle=False) as data:
                contents = {k: data[k] for k in data.files}
        except Exception as exc:  # zipfile, zlib, format errors: all mean a damaged file
            raise RecordError(f"{path}: damaged npz record ({type(exc).__name__}: {exc})") from None
        missing = [k for k in ("meta", *_ARRAYS) if k not in contents]
        if missing:
            raise RecordError(f"{path}: not a complete record, missing {', '.join(missing)}")
        meta = _parse_meta(path, str(contents.pop("meta")))
        arrays = {}
        for name in _ARRAYS:
            a = contents[name]
            if a.dtype.kind not in "biuf":
                raise RecordError(f"{path}: {name} is not numeric (dtype {a.dtype})")
            arrays[name] = a
        return cls(meta, arrays)

    @classmethod
    def _load_csv(cls, path: Path) -> Recording:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise RecordError(f"{path}: cannot read it as text: {exc}") from None
        first, _, body = text.partition("\n")
        meta = _parse_meta(path, first[len(f"# {FORMAT} ") :])
        reader = csv.reader(io.StringIO(body))
        header = next(reader, None)
        expected = [c for _, cols in _ARRAYS.values() for c in cols]
        if header != expected:
            raise RecordError(f"{path}: line 2: expected the header {','.join(expected)}")
        rows = []
        for n, row in enumerate(reader, start=3):
            if not row:
                continue
            if len(row) != len(expected):
                raise RecordError(f"{path}: line {n}: {len(row)} fields, expected {len(expected)}")
            try:
                rows.append(tuple(float(v) for v in row))
            except ValueError:
                raise RecordError(f"{path}: line {n}: a field is not a number") from None
        return cls.from_rows(meta, rows)

    def _validate(self, path: Path) -> None:
        a = self.arrays
        n = len(a["reset"])
        for name, (_, cols) in _ARRAYS.items():
            shape = (n,) if len(cols) == 1 else (n, len(cols))
            if a[name].shape != shape:
                raise RecordError(f"{path}: {name} has shape {a[name].shape}, expected {shape}")
            if not np.all(np.isfinite(a[name])):
                raise RecordError(f"{path}: {name} holds non-finite values")
        for name, (dtype, _) in _ARRAYS.items():
            v = a[name].astype(np.float64)
            if dtype == "bool" and not np.isin(v, (0.0, 1.0)).all():
                raise RecordError(f"{path}: {name} must hold 0 or 1")
            if dtype == "int8" and not np.array_equal(v, np.round(v)):
                raise RecordError(f"{path}: {name} must hold integers")
            a[name] = a[name].astype(dtype)
        if not np.isin(a["command"], (-1, 0, 1)).all():
            raise RecordError(f"{path}: command must be -1, 0 or +1")
        k = len(self.meta["policies"])
        if n and not ((a["policy"] >= 0) & (a["policy"] < k)).all():
            raise RecordError(f"{path}: policy indices must be in 0..{k - 1}")
        if n and not a["reset"][0]:
            raise RecordError(f"{path}: the first step must follow a reset")


def _parse_meta(path: Path, text: str) -> dict[str, Any]:
    try:
        meta = json.loads(text)
    except json.JSONDecodeError:
        raise RecordError(f"{path}: its metadata is not valid JSON") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise RecordError(f"{path}: not a furuta play record (no {FORMAT!r} metadata)")
    if meta.get("version") != VERSION:
        raise RecordError(f"{path}: record version {meta.get('version')!r}, expected {VERSION}")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise RecordError(f"{path}: its metadata lacks {', '.join(missing)}")
    try:
        kwargs = ast.literal_eval(meta["env_kwargs"])
    except (ValueError, SyntaxError, TypeError):
        kwargs = None
    if not isinstance(kwargs, dict):
        raise RecordError(f"{path}: env_kwargs in its metadata is not a dict literal")
    policies = meta["policies"]
    if (
        not isinstance(policies, list)
        or not 1 <= len(policies) <= MAX_POLICIES
        or not all(isinstance(p, str) for p in policies)
    ):
        raise RecordError(f"{path}: policies must be a list of 1 to {MAX_POLICIES} names")
    seed, impulse = meta["seed"], meta["nudge_impulse"]
    if not isinstance(seed, int) or isinstance(seed, bool):
        raise RecordError(f"{path}: seed must be an integer")
    if not isinstance(impulse, (int, float)) or not math.isfinite(impulse):
        raise RecordError(f"{path}: nudge_impulse must be a number")
    return {**meta, "env_kwargs": kwargs}


# -------------------------------------------------------------------------- session
class PlaySession:
    """One plant, the policies one can switch between, the observer, and the record.

    Parameters
    ----------
    env_id : str
        A registered Furuta env id.
    env_kwargs : dict, optional
        Env options (Python literals: they are stored in the record). ``commands``
        is set to "manual" (the keys own the switches); another source is refused.
    policies : sequence of str
        1 to 9 policy names (:func:`experiments.run.policies.make_policy`).
    seed : int
        Seed of the first reset; later resets continue the env's random stream.
    nudge_impulse : float
        Angular impulse of a nudge, N·m·s, applied as a torque over one step.

    Raises
    ------
    ValueError
        On a bad option, an unknown policy, or an env that cannot be made.
    """

    def __init__(
        self,
        env_id: str = "FurutaNav-v0",
        env_kwargs: dict[str, Any] | None = None,
        policies: Sequence[str] = ("hinf",),
        *,
        seed: int = 0,
        nudge_impulse: float = NUDGE_IMPULSE,
    ) -> None:
        import gymnasium as gym

        import furuta_gym  # noqa: F401  (registers the envs)
        from baselines.observer import DisturbanceObserver
        from experiments.run.policies import make_policy

        kwargs = dict(env_kwargs or {})
        if kwargs.get("commands", "manual") != "manual":
            raise ValueError(
                f"furuta play presses the switches from the keyboard: commands must be 'manual', "
                f"not {kwargs['commands']!r}"
            )
        if "render_mode" in kwargs:
            raise ValueError("furuta play draws its own window: do not pass render_mode")
        kwargs["commands"] = "manual"
        try:
            literal = ast.literal_eval(repr(kwargs)) == kwargs
        except (ValueError, SyntaxError):
            literal = False
        if not literal:
            raise ValueError("env options must be Python literals (numbers, strings, tuples...)")
        names = list(policies)
        if not 1 <= len(names) <= MAX_POLICIES:
            raise ValueError(f"give 1 to {MAX_POLICIES} policies (keys 1-9), got {len(names)}")
        if not (math.isfinite(nudge_impulse) and nudge_impulse >= 0):
            raise ValueError(f"the nudge impulse must be >= 0 N·m·s, got {nudge_impulse!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        try:
            # The raw env: no TimeLimit (play as long as you like), no order checks.
            self.env = cast("FurutaEnv", gym.make(env_id, **kwargs).unwrapped)
        except (TypeError, gym.error.Error) as exc:
            raise ValueError(str(exc)) from None
        self.policy_names = names
        self.policies = [make_policy(name, self.env) for name in names]
        self.observer = DisturbanceObserver.for_env(self.env)
        self.dt = self.env.config.dt
        self.nudge_torque = float(nudge_impulse) / self.dt
        self.meta: dict[str, Any] = {
            "env_id": env_id,
            "env_kwargs": kwargs,
            "seed": int(seed),
            "policies": names,
            "nudge_impulse": float(nudge_impulse),
            "control_hz": self.env.config.control_hz,
        }
        self.rows: list[tuple] = []
        self.active = 0
        self.episodes = 0
        self.obs: np.ndarray | None = None
        self.info: dict[str, Any] = {}
        self.w_hat = (math.nan, math.nan)
        self.message: tuple[float, str] | None = None  # (session time, text)
        self._fresh = False  # reset, and no step since
        self._pending_nudge = 0.0
        self.listeners: list[Callable[[PlaySession], None]] = []  # called after reset/step
        self._reset(seed=int(seed))

    # ------------------------------------------------------------- inputs
    @property
    def steps(self) -> int:
        """Control steps since the session started (across resets)."""
        return len(self.rows)

    @property
    def time(self) -> float:
        """Simulated seconds since the session started (across resets)."""
        return self.steps * self.dt

    @property
    def batch(self) -> Any:
        """The env's :class:`furuta_gym.batch.FurutaBatch` (for the renderer's coil currents)."""
        return self.env.batch

    def say(self, text: str) -> None:
        """Show ``text`` for a couple of seconds."""
        self.message = (self.time, text)

    def request_reset(self) -> None:
        """Start a new episode now (a no-op right after a reset: resets do not pile up)."""
        if not self._fresh:
            self._reset(seed=None)

    def switch_policy(self, index: int) -> bool:
        """Hand the plant to policy ``index`` (0-based); it starts from the current observation."""
        if not 0 <= index < len(self.policies):
            self.say(f"no policy {index + 1}: keys 1-{len(self.policies)}")
            return False
        if index != self.active:
            self.active = index
            self.policies[index].reset()
            self.say(f"policy {index + 1}: {self.policy_names[index]}")
        return True

    def nudge(self, sign: float = 1.0) -> None:
        """Queue a nudge (an impulse toward sign·θ2) for the next step."""
        self._pending_nudge += math.copysign(self.nudge_torque, sign)
        self.say("nudge" if sign > 0 else "nudge back")

    def _reset(self, seed: int | None) -> None:
        self.obs, self.info = self.env.reset(seed=seed)
        self.policies[self.active].reset()
        self.observer.reset()
        self.observer.update(self.obs, 0.0)
        self.w_hat = (math.nan, math.nan)
        self.episodes += 1
        self._fresh = True
        self._pending_nudge = 0.0
        for listener in self.listeners:
            listener(self)

    # --------------------------------------------------------------- step
    def step(self, command: int, nudge: float | None = None) -> dict[str, Any]:
        """One control step with the switches at ``command`` and ``nudge`` N·m on the
        pendulum (default: the queued nudges); returns the env's info dict."""
        env = self.env
        if nudge is None:
            nudge, self._pending_nudge = self._pending_nudge, 0.0
        env.set_command(command)
        if nudge:
            env.nudge(nudge)
        assert self.obs is not None  # (set by the reset in __init__)
        obs = self.obs.copy()
        obs[4] = command  # the switch state in force during this step, as the env reports it
        action, _ = self.policies[self.active].predict(obs, deterministic=True)
        self.obs, _, terminated, _, info = env.step(action)
        self.info = info
        w1, _, w3 = self.observer.update(self.obs, info["torque"])
        self.w_hat = (float(w1), float(w3))  # (floats already: one observation)
        self.rows.append(
            (
                self._fresh,
                command,
                nudge,
                self.active,
                float(np.asarray(action).reshape(-1)[0]),
                *info["state"].tolist(),
                info["time"],
                info["torque"],
                info["w"],
                w1,
                w3,
                terminated,
            )
        )
        self._fresh = False
        for listener in self.listeners:
            listener(self)
        if terminated:
            self.say(f"fell at {info['time']:.2f} s: new episode")
            self._reset(seed=None)
        return info

    def recording(self) -> Recording:
        """The record of the session so far."""
        return Recording.from_rows(self.meta, self.rows)

    @classmethod
    def for_recording(cls, rec: Recording, where: str = "the record") -> PlaySession:
        """A session set up as the recorded one was (RecordError if it cannot be)."""
        m = rec.meta
        try:
            return cls(
                m["env_id"],
                m["env_kwargs"],
                m["policies"],
                seed=m["seed"],
                nudge_impulse=m["nudge_impulse"],
            )
        except ValueError as exc:
            raise RecordError(f"{where}: cannot set up its session: {exc}") from None

    def hud(self) -> list[tuple[str, Colour]]:
        """Lines about the session for the text column: policy and message."""
        k = len(self.policies)
        name = self.policy_names[self.active]
        if len(name) > 18:
            name = "..." + name[-15:]
        lines = [(f"policy {self.active + 1}/{k}  {name}", (40, 40, 48))]
        if self.message is not None and self.time - self.message[0] < MESSAGE_TIME:
            lines.append((self.message[1], (30, 110, 60)))
        return lines


# --------------------------------------------------------------------------- inputs
class InputSource(Protocol):
    """What :func:`run_loop` asks for each frame and each step."""

    quit: bool

    def handle(self, event: KeyEvent, session: PlaySession) -> None: ...

    def next_step(self, session: PlaySession) -> tuple[int, float | None] | None: ...

    def hud(self, session: PlaySession) -> list[tuple[str, Colour]]: ...

    def end_frame(self) -> None: ...


class Controls:
    """The keyboard: held arrows are the switches; other keys act at once on the session."""

    def __init__(self) -> None:
        self._held: list[int] = []  # pressed directions, latest last
        self._tap = 0  # pressed and released within this frame: still acts for this frame
        self._down_this_frame: set[int] = set()
        self.quit = False

    @property
    def command(self) -> int:
        """The switch state: the latest held arrow, else a tap of this frame, else 0."""
        return self._held[-1] if self._held else self._tap

    def handle(self, event: KeyEvent, session: PlaySession) -> None:
        """React to one key event (press or release) on the session."""
        key, down = event.key, event.down
        if key in ("left", "right"):
            side = -1 if key == "left" else 1
            if down:
                if side in self._held:
                    self._held.remove(side)  # key repeat
                self._held.append(side)
                self._down_this_frame.add(side)
            elif side in self._held:
                self._held.remove(side)
                if side in self._down_this_frame:
                    self._tap = side
        elif key == "focus":
            self._held.clear()
            self._tap = 0
            self._down_this_frame.clear()
        elif not down:
            return
        elif key in ("q", "quit"):
            self.quit = True
        elif key == "r":
            session.request_reset()
            session.say("reset")
        elif key in ("space", "shift+space"):
            session.nudge(-1.0 if key == "shift+space" else 1.0)
        elif key.isdigit():
            session.switch_policy(int(key) - 1)

    def next_step(self, session: PlaySession) -> tuple[int, None]:
        """The switches for the next step (and the session's queued nudges)."""
        return self.command, None

    def end_frame(self) -> None:
        """Forget the taps of the frame just drawn."""
        self._tap = 0
        self._down_this_frame.clear()

    def hud(self, session: PlaySession) -> list[tuple[str, Colour]]:
        """The help lines drawn on the screen."""
        k = len(session.policies)
        return [
            ("arrows: SW1 / SW2 (hold)", DIM),
            ("space: nudge   r: reset", DIM),
            (f"1-{k}: policy   q: quit" if k > 1 else "q: quit", DIM),
        ]


class ReplayInput:
    """Feeds a record's inputs to a session step by step and checks the states match.

    Attributes
    ----------
    mismatch : int or None
        The first step whose state or action differs from the record's.
    """

    def __init__(self, rec: Recording, name: str = "record") -> None:
        self.rec = rec
        self.name = name
        self.k = 0
        self.quit = False
        self.mismatch: int | None = None
        self.max_error = 0.0

    def handle(self, event: KeyEvent, session: PlaySession) -> None:
        """Only ``q`` acts during a replay: it quits."""
        if event.down and event.key in ("q", "quit"):
            self.quit = True

    def next_step(self, session: PlaySession) -> tuple[int, float] | None:
        """Apply step k's reset and policy; return its command and nudge (None at the end)."""
        rec, k = self.rec, self.k
        if k >= len(rec):
            return None
        if rec["reset"][k]:
            session.request_reset()
        session.switch_policy(int(rec["policy"][k]))
        return int(rec["command"][k]), float(rec["nudge"][k])

    def after_step(self, session: PlaySession) -> None:
        """Compare the step just taken with the record's."""
        rec, k = self.rec, self.k
        row = session.rows[-1]
        state = np.array(row[5:9])
        error = float(np.abs(state - rec["state"][k]).max())
        self.max_error = max(self.max_error, error)
        if self.mismatch is None and (
            error != 0.0
            or np.float32(row[4]) != rec["action"][k]
            or bool(row[0]) != rec["reset"][k]
        ):
            self.mismatch = k
        self.k += 1

    def end_frame(self) -> None:
        """Nothing to do: a replay's inputs are per step."""
        pass

    def hud(self, session: PlaySession) -> list[tuple[str, Colour]]:
        """The replay's name, its step and the first step that differs, if any."""
        lines = [(f"replay {self.name}", DIM), (f"step {self.k} / {len(self.rec)}", DIM)]
        if self.mismatch is not None:
            lines.append((f"differs from step {self.mismatch}", WARN))
        lines.append(("q: quit", DIM))
        return lines


# ----------------------------------------------------------------------------- loop
class Clock(Protocol):
    """What :func:`run_loop` paces its frames with: pygame's ``Clock`` or :class:`FixedClock`."""

    def tick(self, framerate: float = 0) -> float:
        """Wait for the next frame at ``framerate`` frames/s; return the ms since the last."""
        ...


class FixedClock:
    """A clock for running without a screen: every tick reports one frame, at once."""

    def __init__(self) -> None:
        self.ticks = 0

    def tick(self, framerate: float = 0) -> float:
        """Count the frame and report one frame period (ms) at once."""
        self.ticks += 1
        return 1000.0 / framerate


@dataclass
class LoopStats:
    """What :func:`run_loop` did."""

    steps: int = 0
    frames: int = 0
    lagging_frames: int = 0  # frames that dropped simulated time (could not keep up)
    slowest: float = math.inf  # lowest simulated/real speed ratio seen over a second
    ended: str = ""  # "quit", "steps", "replay", "limit" (MAX_SESSION_SECONDS)


class _Pace:
    """The budget of simulated time and the measure of how well the loop keeps up."""

    def __init__(self, dt: float, speed: float) -> None:
        self.step_ms = 1000.0 * dt
        self.speed = speed
        self.cap = max(1, math.ceil(1000.0 * MAX_CATCH_UP * speed / self.step_ms))
        self.budget = 0.0
        self.window: deque[tuple[float, float]] = deque([(0.0, 0.0)])  # (real ms, sim ms)
        self.real = self.sim = 0.0
        self.dropped_at = -math.inf  # real ms of the last dropped debt
        self.ratio = speed

    def steps_for(self, elapsed_ms: float) -> tuple[int, bool]:
        """Steps to run for ``elapsed_ms`` of real time; True if debt was dropped."""
        self.real += elapsed_ms
        self.budget += elapsed_ms * self.speed
        n = int(self.budget / self.step_ms + 1e-9)
        dropped = n > self.cap
        if dropped:
            n, self.budget = self.cap, 0.0
            self.dropped_at = self.real
        else:
            self.budget = max(0.0, self.budget - n * self.step_ms)
        return n, dropped

    def ran(self, n: int) -> None:
        self.sim += n * self.step_ms
        w = self.window
        w.append((self.real, self.sim))
        while len(w) > 2 and self.real - w[1][0] >= 1000.0:
            w.popleft()
        span = w[-1][0] - w[0][0]  # up to the last second of real time
        if span > 0.0:
            self.ratio = (w[-1][1] - w[0][1]) / span

    @property
    def behind(self) -> bool:
        return self.real - self.dropped_at < 1000.0 or self.ratio < 0.9 * self.speed


def run_loop(
    session: PlaySession,
    source: InputSource,
    *,
    clock: Clock,
    events: Callable[[float], Iterable[KeyEvent]] = lambda t: (),
    renderer: Any = None,
    fps: float = 50.0,
    speed: float = 1.0,
    max_steps: int | None = None,
    draw_every_frame: bool = True,
    on_frame: Callable[[Any], None] | None = None,
    notify: Callable[[str], None] = lambda text: print(text, file=sys.stderr),
) -> LoopStats:
    """Run ``session`` from ``source`` (:class:`Controls` or :class:`ReplayInput`) until
    quit, ``max_steps`` session steps, the end of the replay, or
    :data:`MAX_SESSION_SECONDS` of session (the record is held in memory).

    Parameters
    ----------
    clock
        ``tick(fps)`` waits for the next frame and returns the real ms since the
        previous tick: ``pygame.time.Clock()`` for real time, :class:`FixedClock` to
        run as fast as possible with the same steps per frame.
    events
        Called once a frame with the session time; returns the key events.
    renderer
        A :class:`furuta_gym.render.FurutaRenderer` or None. It records every step;
        it draws every frame if ``draw_every_frame``, else only at the end.
    on_frame
        Called with each frame drawn (the array in "rgb_array" mode).
    notify
        Told once each time the loop falls behind real time.
    """
    stats = LoopStats()
    limit = round(MAX_SESSION_SECONDS / session.dt)
    pace = _Pace(session.dt, speed)
    was_behind = False
    after_step = getattr(source, "after_step", None)

    def record(s: PlaySession) -> None:
        if renderer is not None:
            renderer.record_batch(s.batch, 0, w_hat=s.w_hat)

    session.listeners.append(record)
    record(session)
    first = True
    try:
        while True:
            elapsed = clock.tick(fps)
            if first:  # the first tick counts from the clock's creation
                elapsed, first = 1000.0 / fps, False
            for event in events(session.time):
                source.handle(event, session)
            if source.quit:
                stats.ended = "quit"
                break
            n, dropped = pace.steps_for(elapsed)
            stats.lagging_frames += dropped
            done, ran = False, 0
            for _ in range(n):
                inputs = source.next_step(session)
                if inputs is None:
                    stats.ended, done = "replay", True
                    break
                session.step(*inputs)
                ran += 1
                stats.steps += 1
                if after_step is not None:
                    after_step(session)
                if max_steps is not None and session.steps >= max_steps:
                    stats.ended, done = "steps", True
                    break
                if session.steps >= limit:
                    notify(
                        f"furuta play: the session reached its limit of "
                        f"{MAX_SESSION_SECONDS:g} s (simulated); stopping"
                    )
                    stats.ended, done = "limit", True
                    break
            pace.ran(ran)
            stats.slowest = min(stats.slowest, pace.ratio)
            behind = pace.behind
            if behind and not was_behind:
                notify(
                    f"furuta play: cannot keep up with real time (×{pace.ratio:.2f} of ×{speed:g});"
                    " try a lower --speed"
                )
            was_behind = behind
            source.end_frame()
            if renderer is not None and (draw_every_frame or done):
                frame = renderer.render(_hud(session, source, pace, speed))
                stats.frames += 1
                if on_frame is not None:
                    on_frame(frame)
            if done:
                break
    finally:
        session.listeners.remove(record)
    return stats


def _hud(session: PlaySession, source: Any, pace: _Pace, speed: float) -> list:
    if pace.behind:
        rate = (f"cannot keep up: ×{pace.ratio:.2f}", WARN)
    else:
        rate = (f"real time ×{speed:g}", DIM)
    return [*session.hud(), rate, *source.hud(session)]
