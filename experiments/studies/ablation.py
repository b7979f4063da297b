"""The learned-agents ablation: what each training choice of the FurutaNav-v0 recipe gives.

    python -m experiments.studies.ablation --out DIR full=RUN no-dr=RUN no-history=RUN ... \
        [--md FILE]

Every ``LABEL=RUN`` is a trained run (or a shipped agent's seed directory, or several
directories joined by commas, pooled as seeds). The variants are scored by ``furuta
evaluate`` on the same episodes (hold, pulses, operator, Monte Carlo; ``hinf`` and ``lqr``
beside them), and :func:`experiments.report.writer.ablation_table` prints the fall rate, RMS
tracking and RMS torque per scenario; ``--md`` also writes that table (atomically). The labels
known to :data:`WHAT` get their description; others are printed as given.

The runs of the ablation table of docs/site/training.md (seed 0 each, 1.5M steps,
``ppo.yml``'s FurutaNav-v0 entry with one change)::

    furuta train --algo ppo --env FurutaNav-v0 --seed 0 --out runs/full
    furuta train ... --env-kwargs param_ranges=None sensor_ranges=None --out runs/no-dr
    furuta train ... --env-kwargs history=0 --out runs/no-history
    furuta train ... --env-kwargs "reward_weights={'rate': 0.05, 'effort': 0.05}" --out runs/no-cost
    furuta train ... --residual lqr --out runs/residual-lqr
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["WHAT", "main"]

#: label -> what differs from the full recipe
WHAT = {
    "full": "the recipe of ppo.yml (θ1 masked, history 3, plant and sensor randomization, "
    "rate and effort weights 1)",
    "no-dr": "no randomization (param_ranges and sensor_ranges off)",
    "no-history": "no history (history 0)",
    "no-cost": "rate and effort weights 0.05 (the earlier reward)",
    "residual-lqr": "the recipe as a residual on LQR (--residual lqr)",
    "hinf": "baseline: the paper's controller (16)",
    "lqr": "baseline: LQR",
}
SCENARIOS = ("hold", "pulses", "operator", "montecarlo")


def main(argv: list[str] | None = None) -> int:
    """Score the trained variants (``LABEL=RUN``) with ``furuta evaluate`` and print the table."""
    parser = argparse.ArgumentParser(
        prog="python -m experiments.studies.ablation", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("variants", nargs="+", metavar="LABEL=RUN", help="the trained variants")
    parser.add_argument("--out", required=True, type=Path, help="furuta evaluate's result dir")
    parser.add_argument("--md", type=Path, default=None, help="also write the table here")
    parser.add_argument("--episodes", type=int, default=None, help="episodes per scenario")
    args = parser.parse_args(argv)
    for item in args.variants:
        if "=" not in item:
            parser.error(f"expected LABEL=RUN, got {item!r}")

    from experiments.cli import main as furuta
    from experiments.report.writer import ablation_table
    from furuta_gym.runinfo import atomic_write

    argv_eval = ["evaluate", "--policy", "hinf", "--policy", "lqr", "--no-progress"]
    for item in args.variants:
        argv_eval += ["--policy", item]
    for scenario in SCENARIOS:
        argv_eval += ["--scenario", scenario]
    if args.episodes is not None:
        argv_eval += ["--episodes", str(args.episodes)]
    status = furuta([*argv_eval, "--out", str(args.out)])
    if status:
        return int(status)
    rows = json.loads((args.out / "results.json").read_text(encoding="utf-8"))["summary"]
    labels = [item.partition("=")[0] for item in args.variants] + ["hinf", "lqr"]
    table = ablation_table(rows, [(label, WHAT.get(label, label)) for label in labels])
    print(table)
    if args.md is not None:
        atomic_write(args.md, table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
