"""The ``furuta`` command line: one entry point for every package of the project.

Each subcommand lives in its own module of :mod:`experiments.cli`, with a
``HELP`` line, ``add_arguments(parser)`` and ``run(args) -> int``; heavy
imports happen inside ``run``. Usage errors exit with status 2 (argparse's
convention), failures of the work itself with 1.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from experiments.errors import JobFailed, UsageError  # re-exported: the CLI's errors

__all__ = ["COMMANDS", "JobFailed", "UsageError", "main"]

#: subcommand -> module that implements it
COMMANDS = {
    "train": "experiments.cli.train",
    "tune": "experiments.cli.tune",
    "rollout": "experiments.cli.rollout",
    "design": "experiments.cli.design",
    "certify": "experiments.cli.certify",
    "play": "experiments.cli.play",
    "evaluate": "experiments.cli.evaluate",
    "reproduce": "experiments.cli.reproduce",
    "compare": "experiments.cli.compare",
    "leaderboard": "experiments.cli.leaderboard",
    "bench": "experiments.cli.bench",
    "export-policy": "experiments.cli.export",
}


def _version() -> str:
    from furuta_gym import __version__

    return __version__


def plain(text: str | None) -> str | None:
    """A module docstring as --help text: reStructuredText's ``x`` and :role:`x` become x."""
    if text is None:
        return None
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", text)
    return text.replace("``", "")


def build_parser() -> argparse.ArgumentParser:
    """The ``furuta`` parser: one subparser per entry of :data:`COMMANDS`, with its ``--help``."""
    parser = argparse.ArgumentParser(
        prog="furuta",
        description=(
            "furuta-gym: the Furuta pendulum with magnetic navigation commands "
            "(Pujol-Vazquez et al., 2018), its H∞-LMI baseline and learned agents."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"furuta-gym {_version()}", help="print the version"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(
            name,
            help=module.HELP,
            description=plain(module.__doc__),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``furuta`` on ``argv`` (``sys.argv[1:]`` by default); return the exit status.

    Usage errors exit 2 with one line, failures of the work return 1, Ctrl-C 130 and
    SIGTERM 143.
    """
    from furuta_gym.determinism import KernelPinError, apply

    try:  # before anything imports torch: CPU-independent kernels (furuta_gym.determinism)
        apply()
    except KernelPinError as exc:
        print(f"furuta: error: {exc}", file=sys.stderr)
        return 1
    from furuta_gym.runinfo import DirectoryLocked, OutputRefused, Terminated, sigterm_interrupts

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with sigterm_interrupts():  # SIGTERM saves and exits like Ctrl-C (status 143)
            return int(args._module.run(args) or 0)
    except (UsageError, DirectoryLocked, OutputRefused) as exc:
        parser.exit(2, f"furuta {args.command}: error: {exc}\n")
    except JobFailed as exc:  # the work failed in a worker: which job, and why
        print(f"furuta {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except RuntimeError as exc:  # a committed design gone stale (baselines.designs)
        designs = sys.modules.get("baselines.designs")
        if designs is None or not isinstance(exc, designs.StaleDesignError):
            raise
        print(f"furuta {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(f"furuta {args.command}: interrupted", file=sys.stderr)
        return Terminated.exit_code if isinstance(exc, Terminated) else 130
    except OSError as exc:  # a full disk, a vanished directory: files are written atomically
        print(
            f"furuta {args.command}: error: {exc} (each output file, and each result set, "
            "is as it was before or complete: nothing is left half-written)",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
