"""Argument helpers shared by the ``furuta`` subcommands."""

from __future__ import annotations

import argparse
import ast
import math
from collections.abc import Callable
from typing import Any

from furuta_gym.safeio import short

__all__ = [
    "add_env_arguments",
    "check_out_dir",
    "check_out_file",
    "integer_at_least",
    "make_env",
    "non_negative_int",
    "parse_env_kwargs",
]


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0 (seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def integer_at_least(minimum: int) -> Callable[[str], int]:
    """argparse type: an integer >= ``minimum``; accepts 2e5-style integral floats.

    Parameters
    ----------
    minimum : int
        The smallest value accepted (1: "positive").

    Returns
    -------
    callable
        ``parse(text) -> int``, raising :class:`argparse.ArgumentTypeError` on bad text.
    """

    def parse(text: str) -> int:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not math.isfinite(value) or value != int(value):
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
        if value < minimum:
            what = "positive" if minimum == 1 else f">= {minimum}"
            raise argparse.ArgumentTypeError(f"must be {what}, got {text}")
        return int(value)

    return parse


def check_out_dir(path: Any, option: str = "--out") -> None:
    """Raise UsageError (exit 2) unless ``path`` is, or can be made, a writable directory."""
    import os
    from pathlib import Path

    from experiments.errors import UsageError

    path = Path(path)
    if path.exists() and not path.is_dir():
        from furuta_gym.runinfo import node_kind

        kind = node_kind(path.stat().st_mode)
        raise UsageError(f"{option} {path}: it is {kind}, not a directory")
    existing = path
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"{option} {path}: {existing} is a file, not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{option} {path}: {existing} is not writable")


def check_out_file(path: Any, option: str) -> None:
    """Raise UsageError (exit 2) if the output file ``path`` exists and is not a regular file.

    A FIFO, device node, socket, directory or symlink is refused, never replaced
    (:func:`furuta_gym.runinfo.check_output_path`); checked before the work.
    """
    from experiments.errors import UsageError
    from furuta_gym.runinfo import OutputRefused, check_output_path

    if path is None:
        return
    try:
        check_output_path(path)
    except OutputRefused as exc:
        raise UsageError(f"{option} {exc}") from None


def parse_env_kwargs(items: list[str] | None, option: str = "--env-kwargs") -> dict[str, Any]:
    """``["key=value", ...]`` -> dict; values are Python literals (numbers, tuples, dicts...)
    or else plain strings. Raises UsageError (naming ``option``) on an item without ``=``."""
    from experiments.errors import UsageError

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{option} expects key=value, got {short(item)}")
        try:
            value = ast.literal_eval(raw)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            value = raw
        out[key.strip()] = value
    return out


def add_env_arguments(
    parser: argparse.ArgumentParser, default_env: str = "FurutaNav-v0", *, from_run: bool = False
) -> None:
    """--env and --env-kwargs. ``from_run``: --env defaults to None, for the command to
    take the training env of its --policy run (experiments.run.policies.default_env)."""
    import furuta_gym

    parser.add_argument(
        "--env",
        default=None if from_run else default_env,
        choices=list(furuta_gym.ENV_IDS),
        help=(
            f"environment id (default: the env a trained --policy run trained on, else "
            f"{default_env})"
            if from_run
            else f"environment id (default {default_env})"
        ),
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        metavar="KEY=VALUE",
        default=[],
        help="environment options (furuta_gym.FurutaConfig fields), e.g. commands=pulses "
        "angle_noise_std=1e-3 'param_ranges={\"m_w\": (0.015, 0.021)}'",
    )


def make_env(env_id: str, env_kwargs: dict[str, Any], **extra: Any):
    """gymnasium.make with option errors turned into usage errors (exit 2)."""
    import gymnasium as gym

    import furuta_gym  # noqa: F401  (registers the envs)
    from experiments.errors import UsageError

    try:
        return gym.make(env_id, **env_kwargs, **extra)
    except (TypeError, ValueError) as exc:
        raise UsageError(str(exc)) from None


def furuta_command_line() -> str | None:
    """The command line as ``furuta ...`` when this process is the ``furuta`` command (the
    script, or ``python -m experiments.cli``), else None (called from Python)."""
    import shlex
    import sys
    from pathlib import Path

    if not sys.argv:
        return None
    first = Path(sys.argv[0])
    if first.name == "furuta" or first.parts[-3:] == ("experiments", "cli", "__main__.py"):
        return shlex.join(["furuta", *sys.argv[1:]])
    return None
