"""Atomic result files and run provenance, shared by the agents and the experiments.

Every result file of the project is written through :func:`atomic_write`:
the bytes go to a temporary file in the same directory (named by
:func:`temp_path`, with our pid and a random token), are flushed to disk,
then renamed over the target, so an interrupted run leaves either the old
file or the new one, never a truncated one. A target that exists and is not
a regular file (a FIFO, device node, socket or symlink) is refused
(:class:`OutputRefused`), never replaced. :func:`atomic_write_set` writes
several files as one set: all of them or none.

:func:`provenance` records what produced a result: package versions, the
Python and platform, and the git commit of the working tree (with a flag if
it has uncommitted changes).

:func:`sigterm_interrupts` makes SIGTERM (sent by ``timeout``, Slurm, ``docker
stop``, systemd) raise :class:`Terminated`, a KeyboardInterrupt, so that
everything that saves its work on Ctrl-C saves it on SIGTERM too;
:func:`deferred_interrupts` holds both while files are written.

:func:`directory_lock` makes one process at a time the writer of a directory
(a ``.lock`` file with its pid and host; a lock whose process is gone is
taken over), and :func:`remove_orphan_temp_files` deletes the temporary files
a killed writer left (only names of ours, only in that directory).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import platform
import re
import secrets
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from importlib import metadata
from pathlib import Path
from typing import IO, Any

from furuta_gym._version import __version__

__all__ = [
    "DirectoryLocked",
    "OutputRefused",
    "Terminated",
    "atomic_open",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_set",
    "check_output_path",
    "deferred_interrupts",
    "directory_lock",
    "json_text",
    "node_kind",
    "provenance",
    "remove_orphan_temp_files",
    "sha256",
    "sigterm_interrupts",
    "temp_path",
]

PACKAGES = (
    "furuta-gym",
    "numpy",
    "numba",
    "scipy",
    "gymnasium",
    "stable-baselines3",
    "torch",
    "cvxpy",
    "clarabel",
    "matplotlib",
)


#: Every temporary name of ours is ``.<name>.furuta-<pid>-<token>.tmp`` (:func:`temp_path`):
#: :func:`remove_orphan_temp_files` removes only names of this form, of dead processes.
TEMP_MARKER = "furuta"
_TEMP_NAME = re.compile(r"^\.(?P<name>.+)\.furuta-(?P<pid>[0-9]+)-(?P<token>[a-z0-9_]{8,})\.tmp$")


class OutputRefused(ValueError):
    """An output path exists and is not a regular file (a FIFO, device, socket or symlink).

    The writers never replace such a node nor write through it: the CLI exits with status 2.
    """


def temp_path(target: str | os.PathLike) -> Path:
    """A fresh temporary name for ``target``, beside it: ``.<name>.furuta-<pid>-<token>.tmp``.

    The pid and the random token mark it as ours: :func:`remove_orphan_temp_files`
    deletes nothing else.
    """
    target = Path(target)
    return target.with_name(
        f".{target.name}.{TEMP_MARKER}-{os.getpid()}-{secrets.token_hex(6)}.tmp"
    )


def node_kind(mode: int) -> str:
    """What a file of ``st_mode`` ``mode`` is, for messages: ``"a file"``, ``"a FIFO"``..."""
    kinds = (
        (stat.S_ISREG, "a file"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a device node"),
        (stat.S_ISBLK, "a device node"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((text for test, text in kinds if test(mode)), "not a regular file")


def check_output_path(path: str | os.PathLike) -> Path:
    """``path`` if it does not exist or is a regular file; else :class:`OutputRefused`.

    A symlink (even to a regular file), FIFO, device node or socket is refused, as is
    a directory (a file was asked for): the write-to-temp-then-rename of
    :func:`atomic_open` would replace the node by a regular file.
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise OutputRefused(
            f"{path}: cannot check the output path ({exc.strerror or exc})"
        ) from None
    if stat.S_ISREG(st.st_mode):
        return path
    kind = node_kind(st.st_mode)
    raise OutputRefused(
        f"{path} exists and is {kind}: the writers replace only regular files "
        "(give a new path, or remove it first)"
    )


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file that replaces ``path`` when the block exits without error.

    Raises
    ------
    OutputRefused
        ``path`` exists and is not a regular file (:func:`check_output_path`), before
        anything is written.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes only ('w' or 'wb'), got mode {mode!r}")
    target = check_output_path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.{TEMP_MARKER}-{os.getpid()}-", suffix=".tmp", dir=target.parent
    )
    try:
        text: dict[str, Any] = {"encoding": "utf-8"} if mode == "w" else {}
        with os.fdopen(fd, mode, **text) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give a normal file's mode
        check_output_path(target)  # a node made while we wrote is not replaced either
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike, data: bytes | str) -> Path:
    """Write ``data`` (bytes or text) to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb" if isinstance(data, bytes) else "w") as f:
        f.write(data)
    return Path(path)


def _jsonable(value: Any) -> Any:
    """Replace non-finite floats by None (JSON has no NaN) and numpy scalars by Python ones."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return _jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(obj: Any) -> str:
    """``obj`` as the indented JSON text of :func:`atomic_write_json` (NaN and inf: null)."""
    return json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n"


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically. NaN and inf become null."""
    return atomic_write(path, json_text(obj))


def _git(*args: str) -> str | None:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", *args], cwd=root, capture_output=True, text=True, timeout=5, check=True
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def provenance() -> dict[str, Any]:
    """Versions, platform and git commit, for the metadata of a run."""
    versions: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    if "furuta-gym" in versions:
        # The code that ran (an editable install's metadata keeps the version it was made with).
        versions["furuta-gym"] = __version__
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "versions": versions,
        "git_commit": commit,
        "git_dirty": None if status is None else bool(status),
    }


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (under :func:`sigterm_interrupts`): handled like Ctrl-C, exit 143."""

    exit_code = 128 + signal.SIGTERM


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated(f"terminated by signal {signum}")


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold a Ctrl-C or SIGTERM arriving while files are written until they are (main thread).

    The signal is then delivered to the handler that was in place (so a
    KeyboardInterrupt or :class:`Terminated` follows the save, not during it).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[Any] = []
    signals = (signal.SIGINT, signal.SIGTERM)
    previous = {s: signal.signal(s, lambda *args: received.append(args)) for s in signals}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        if received:
            handler = previous[received[0][0]]
            if callable(handler):
                handler(*received[0])
            elif handler == signal.SIG_DFL:
                signal.raise_signal(received[0][0])


def sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


LOCK_FILE = ".lock"


class DirectoryLocked(RuntimeError):
    """Another live process holds the directory's lock (the message names it)."""


def _holder(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _alive(pid: Any) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


@contextlib.contextmanager
def directory_lock(directory: str | os.PathLike, what: str = "directory") -> Iterator[Path]:
    """Hold the exclusive writer's lock of ``directory`` (created if needed) within the block.

    The lock is the file ``directory/.lock``, created exclusively, holding
    ``{"pid", "host", "since", "command"}``. A lock left by a process that is
    gone (same host, no such pid; or an unreadable file older than a minute)
    is stale and taken over. On exit the lock is removed, and the directory
    too if nothing else is in it.

    Raises
    ------
    DirectoryLocked
        A live process holds it; the message names its pid, host and start.
    OSError
        The directory cannot be created or written (e.g. it is a file).
    """
    from datetime import datetime, timezone

    directory = Path(directory)
    created = not directory.exists()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK_FILE
    me = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "since": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
    }
    for _attempt in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is None:
                age = time.time() - path.stat().st_mtime if path.exists() else 0.0
                stale = age > 60.0
            else:
                stale = holder.get("host") == me["host"] and not _alive(holder.get("pid"))
            if not stale:
                who = (
                    f"pid {holder.get('pid')} on {holder.get('host')} since {holder.get('since')}"
                    if holder
                    else "a process that is still writing its lock"
                )
                raise DirectoryLocked(
                    f"{directory} is in use: {what} held by {who} ({path}); wait for it to "
                    f"finish, or delete {path} if that process is gone"
                ) from None
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(me, f)
        break
    else:  # pragma: no cover (another process took the stale lock between our attempts)
        raise DirectoryLocked(f"{directory} is in use: its lock {path} was just taken")
    try:
        yield path
    finally:
        holder = _holder(path)
        if holder is not None and holder.get("pid") == me["pid"]:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
        if created:
            with contextlib.suppress(OSError):
                directory.rmdir()  # only if empty: a run that failed before writing


def remove_orphan_temp_files(directory: str | os.PathLike) -> list[Path]:
    """Delete the temporary files and folders our writers left in ``directory``; returns them.

    Only names of the form :func:`temp_path` makes (``.<name>.furuta-<pid>-<token>.tmp``)
    whose pid is no live process are removed, and only in ``directory`` itself, never
    below it: a user's ``.draft.tmp``, or a folder of ours' look-alikes, is left alone.
    A symlink of that name is unlinked, never followed. Call it while holding the
    directory's lock.
    """
    import shutil

    removed: list[Path] = []
    root = Path(directory)
    if not root.is_dir():
        return removed
    for p in sorted(root.iterdir()):
        m = _TEMP_NAME.match(p.name)
        if m is None or int(m["pid"]) == os.getpid() or _alive(int(m["pid"])):
            continue  # not ours, or a live writer's (this process's included)
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            p.unlink(missing_ok=True)
        removed.append(p)
    return removed


def atomic_write_set(
    directory: str | os.PathLike, files: Mapping[str, bytes | str]
) -> dict[str, Path]:
    """Write the files ``{name: data}`` into ``directory`` as one set: all of them, or none.

    Every file is first written whole to a temporary file (a full disk fails
    here, with the previous set untouched); then each previous file is renamed
    aside, each new one renamed into place, in the order given, and the
    previous ones deleted. If a rename fails, the previous set is renamed back.
    Hold the directory's lock around it; readers check a set with a hash list
    of its own (e.g. ``experiments.protocol.aggregate.check_result_set``).

    Raises
    ------
    OutputRefused
        One of the names exists and is not a regular file (nothing is written).
    OSError
        The set could not be written; the previous set (if any) is as it was.
    """
    root = Path(directory)
    targets = {name: check_output_path(root / name) for name in files}
    root.mkdir(parents=True, exist_ok=True)
    temps: dict[str, Path] = {}
    aside: dict[str, Path] = {}
    placed: list[str] = []
    try:
        for name, data in files.items():
            temps[name] = tmp = temp_path(targets[name])
            binary = isinstance(data, bytes)
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            text: dict[str, Any] = {} if binary else {"encoding": "utf-8"}
            with os.fdopen(fd, "wb" if binary else "w", **text) as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
        for name in files:
            if os.path.lexists(targets[name]):
                aside[name] = temp_path(targets[name])
                os.replace(targets[name], aside[name])
        for name in files:
            os.replace(temps[name], targets[name])
            del temps[name]
            placed.append(name)
    except BaseException:
        for name in placed:  # new files back out
            with contextlib.suppress(OSError):
                os.unlink(targets[name])
        for name, old in aside.items():  # the previous set back in
            with contextlib.suppress(OSError):
                os.replace(old, targets[name])
        aside.clear()
        for tmp in temps.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    finally:
        for old in aside.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(old)
    return targets
