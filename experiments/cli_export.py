"""Convert a trusted run saved without the safe policy files.

Evaluation (rollout, evaluate, play, compare, --replay) reads only the safe
policy files, policy.json and policy.pt (agents.policy_format), and never
unpickles. Runs saved by an older furuta-gym lack them. This command loads
the run's model.zip and vecnormalize.pkl with Stable-Baselines3 -- which
UNPICKLES them, running any code they hold: use it only on runs you trust --
and writes the safe files beside them, for the run, its best/ and every
checkpoint.

Example: furuta export-policy runs/ppo-FurutaHold-v0-seed0
"""

from __future__ import annotations

import argparse

HELP = "write the safe policy files of a trusted older run (unpickles it)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run", metavar="DIR", help="the run directory (or one snapshot in it)")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from agents import RunError
    from agents.rundir import export_policy, snapshots
    from experiments.errors import UsageError

    directory = Path(args.run)
    try:
        found = snapshots(directory) if directory.is_dir() else []
        if not found:
            raise UsageError(f"{directory}: no snapshot (metadata.json) to convert")
        for snapshot in found:
            export_policy(snapshot)
            print(f"wrote {snapshot / 'policy.json'}")
    except RunError as exc:
        raise UsageError(str(exc)) from None
    return 0
