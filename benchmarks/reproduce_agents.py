"""Every shipped agent regenerates bit for bit: retrain each from its recorded command.

    python -m benchmarks.reproduce_agents [NAME[:SEED] ...]

Runs ``furuta reproduce --agent NAME [--seed SEED]`` (see
:mod:`experiments.reproduce_agent`) for each argument, default every shipped
agent and seed, and prints one line per seed and the total wall time. Exit
status 0 when every ``policy.pt`` came out identical, 1 otherwise, 2 on a bad
argument. A benchmark, not a test: one seed of ppo-residual-lqr trains 1.5M
steps (2.2 min on an idle core), of ppo-residual-swingup 1M (4.4-5.5 min).
The shipped agents were trained under the kernel pins
(:mod:`furuta_gym.determinism`), which make training CPU-independent
(``python -m benchmarks.train_determinism`` emulates other CPUs).
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.reproduce_agents", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument(
        "agents", nargs="*", metavar="NAME[:SEED]", help="default: every shipped agent, every seed"
    )
    args = parser.parse_args(argv)

    from agents.pretrained import shipped
    from experiments.reproduce_agent import reproduce

    wanted: list[tuple[str, int | None]] = []
    for item in args.agents or list(shipped()):
        name, sep, seed = item.partition(":")
        if sep and not seed.isdigit():
            parser.error(f"expected NAME or NAME:SEED, got {item!r}")
        wanted.append((name, int(seed) if sep else None))
    start = time.perf_counter()
    outcomes = []
    for name, seed in wanted:
        try:
            outcomes += reproduce(name, seed, progress_bar=sys.stderr.isatty())
        except LookupError as exc:
            parser.error(str(exc.args[0]))
    same = sum(o.identical for o in outcomes)
    print(
        f"{same} of {len(outcomes)} shipped seed(s) identical, "
        f"{time.perf_counter() - start:.0f} s in all"
    )
    return 0 if same == len(outcomes) else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
