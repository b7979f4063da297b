"""Every shipped agent regenerates bit for bit: retrain each from its recorded command.

    python -m benchmarks.reproduce_agents [NAME[:SEED] ...]

Runs ``furuta reproduce --agent NAME --seed SEED`` (see
:mod:`experiments.cli.reproduce_agent`) for each seed of each argument, default every
shipped agent and seed, each as its own ``python -m experiments.cli`` process
(benchmarks import nothing of experiments), and prints the total wall time. Exit
status 0 when every ``policy.pt`` came out identical, 1 otherwise, 2 on a bad
argument (an unknown name or seed, as ``furuta reproduce`` says it).
A benchmark, not a test: one seed of ppo-residual-lqr trains 1.5M
steps (2.2 min on an idle core), of ppo-residual-swingup 1M (4.4-5.5 min).
The shipped agents were trained under the kernel pins
(:mod:`furuta_gym.determinism`), which make training CPU-independent
(``python -m benchmarks.train_determinism`` emulates other CPUs).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Reproduce the shipped agents named in ``argv`` (default: all); return the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.reproduce_agents", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "agents", nargs="*", metavar="NAME[:SEED]", help="default: every shipped agent, every seed"
    )
    args = parser.parse_args(argv)

    from agents.pretrained import shipped

    agents = shipped()
    wanted: list[tuple[str, str]] = []
    for item in args.agents or list(agents):
        name, sep, seed = item.partition(":")
        if sep and not seed.isdigit():
            parser.error(f"expected NAME or NAME:SEED, got {item!r}")
        if sep:
            wanted.append((name, str(int(seed))))
        else:  # every shipped seed of NAME (an unknown NAME: furuta reproduce says so)
            seeds = [p.name.rpartition("-seed")[2] for p in agents.get(name, ())]
            wanted += [(name, s) for s in seeds] or [(name, "")]
    start = time.perf_counter()
    same = 0
    for name, seed in wanted:
        command = [sys.executable, "-m", "experiments.cli", "reproduce", "--agent", name]
        status = subprocess.run([*command, "--seed", seed] if seed else command).returncode
        if status == 2:  # an unknown name or seed: furuta reproduce printed why
            return 2
        same += status == 0
    print(
        f"{same} of {len(wanted)} shipped seed(s) identical, "
        f"{time.perf_counter() - start:.0f} s in all"
    )
    return 0 if same == len(wanted) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
