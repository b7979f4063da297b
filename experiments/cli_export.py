"""Convert a trusted run saved without the safe policy files.

Evaluation (rollout, evaluate, play, compare, --replay) reads only the safe
policy files, policy.json and policy.pt (agents.policy_format), and never
unpickles. Runs saved by an older furuta-gym lack them. This command loads
the run's model.zip and vecnormalize.pkl with Stable-Baselines3 -- which
UNPICKLES them, running any code they hold: use it only on runs you trust --
and writes the safe files beside them, for the run, its best/ and every
checkpoint.

It first prints what it will unpickle, then asks; --yes skips the question, and
without a terminal on stdin it refuses unless given --yes.

Example: furuta export-policy --yes runs/ppo-FurutaHold-v0-seed0
"""

from __future__ import annotations

import argparse

HELP = "write the safe policy files of a trusted older run (unpickles it)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="DIR", help="the run directory (or one snapshot in it)")
    parser.add_argument(
        "--yes",
        action="store_true",
        help="unpickle without asking (needed when stdin is not a terminal)",
    )


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from agents import RunError
    from agents.rundir import export_policy, snapshots
    from experiments.cli import UsageError

    directory = Path(args.run)
    try:
        found = snapshots(directory) if directory.is_dir() else []
        if not found:
            raise UsageError(f"{directory}: no snapshot (metadata.json) to convert")
        print(
            f"furuta export-policy: will unpickle model.zip and vecnormalize.pkl of "
            f"{len(found)} snapshot(s) in {directory}: this runs any code those files hold",
            file=sys.stderr,
        )
        if not args.yes:
            if not sys.stdin.isatty():
                raise UsageError("stdin is not a terminal: pass --yes to unpickle a run you trust")
            if input("continue? [y/N] ").strip().lower() not in ("y", "yes"):
                print("furuta export-policy: nothing converted", file=sys.stderr)
                return 1
        for snapshot in found:
            export_policy(snapshot)
            print(f"wrote {snapshot / 'policy.json'}")
    except RunError as exc:
        raise UsageError(str(exc)) from None
    return 0
