"""Score policies on named scenarios, with batched rollouts and confidence intervals.

Every policy plays the same episodes of every scenario (same env options,
same episode seeds; see experiments.protocol.scenarios). Writes into --out:
results.json (schema in experiments.protocol.aggregate), results.csv (one row per
policy × scenario × metric), episodes.csv (one row per episode) and
results.md (Markdown tables), and prints a short table.

A policy is a baseline (hinf, hinf-ideal, lqr, zero, swingup), a trained run's
directory, or LABEL=DIR1,DIR2,... for one agent trained with several seeds
(episodes pooled over the seeds). A scenario is a name (hold, pulses,
operator, montecarlo, swingup, swingup-montecarlo, a family level such as
m_w@+20%), a family name (all its levels), main, quick, all (holding and
navigation) or swingup-all; --list shows them. --scenario-file FILE.yaml
adds your own (see docs/site/protocol.md).

Examples:
  furuta evaluate --policy hinf --policy lqr --scenario operator --episodes 20 --out eval
  furuta evaluate --policy hinf --policy sac=runs/sac-FurutaNav-v0-seed0,runs/sac-FurutaNav-v0-seed1
  furuta evaluate --policy hinf --scenario delay --scenario montecarlo
  furuta evaluate --policy hinf --policy lqr --scenario-file my_scenarios.yaml
  furuta evaluate --policy swingup --scenario swingup --scenario swingup-montecarlo
  furuta evaluate --policy hinf --policy ppo-residual-lqr --scenario all --jobs 2  # 2 processes
  furuta evaluate --policy hinf --policy ppo-residual-lqr --scenario all --ray auto  # Ray

--jobs N and --ray ADDRESS spread the (policy source × scenario) shards over
local processes or Ray workers; the numbers are the same bit for bit.
"""

from __future__ import annotations

import argparse
import sys

HELP = "score policies on named scenarios (mean, 95 %% CI, CVaR, ratio to hinf or swingup)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta evaluate`` to ``parser``."""
    parser.add_argument(
        "--policy",
        action="append",
        metavar="POLICY",
        help="a baseline (hinf, hinf-ideal, lqr, zero, swingup, ...), a shipped agent "
        "(ppo-residual-lqr, ...: --list-policies), a run directory, or LABEL=DIR1,DIR2,... "
        "(one agent, several training seeds); repeat for more",
    )
    parser.add_argument(
        "--scenario",
        action="append",
        metavar="NAME",
        help="a scenario, a family (all its levels), main, quick, all or swingup-all; repeat "
        "for more "
        "(default: main = hold, pulses, operator)",
    )
    parser.add_argument(
        "--scenario-file",
        action="append",
        default=[],
        metavar="FILE.yaml",
        help="your own scenarios from a YAML file: a mapping or a list of mappings with the keys "
        "name, env_id, options (env options; params: a set name or FurutaParams fields over "
        "table2), episodes, seed and optional description; repeat for more files. Without "
        "--scenario, only these are evaluated",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="episodes per scenario (default: each scenario's own, 20-100)",
    )
    parser.add_argument(
        "--out", default="results", metavar="DIR", help="output directory (default results/)"
    )
    parser.add_argument("--list", action="store_true", help="list the scenarios and exit")
    parser.add_argument(
        "--list-policies",
        action="store_true",
        help="list the policies known by name (baselines, shipped pretrained agents) and exit",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    from experiments.run.executors import add_executor_arguments

    add_executor_arguments(parser)


def list_scenarios() -> str:
    """The scenarios and families, one per line."""
    from experiments.protocol.scenarios import (
        FAMILIES,
        MAIN,
        MONTECARLO,
        SWINGUP,
        SWINGUP_FAMILIES,
        SWINGUP_MONTECARLO,
    )

    lines = ["main scenarios:"]
    for s in (*MAIN, MONTECARLO, SWINGUP, SWINGUP_MONTECARLO):
        lines.append(f"  {s.name:12s} {s.episodes:4d} episodes, seeds {s.seed}+i: {s.description}")
    lines.append("robustness families (levels of the operator or swingup scenario; name@level):")
    for f in (*FAMILIES.values(), *SWINGUP_FAMILIES.values()):
        levels = ", ".join(s.name for s in f.levels)
        lines.append(f"  {f.name:12s} {f.description}: {levels}")
    return "\n".join(lines)


def parse_policies(items: list[str]) -> list:
    """PolicySpecs from --policy values; loads agents now so that a bad run exits 2.

    Agents run on one torch thread (small MLPs are fastest on one; the CPU is shared).
    """
    from experiments.errors import UsageError
    from experiments.protocol.records import PolicySpec
    from experiments.run.rollout import PolicySource, parse_policy

    specs: list[PolicySpec] = []
    for item in items:
        try:
            spec = parse_policy(item)
            if spec.kind == "agent":
                import torch

                torch.set_num_threads(1)
                for i in range(len(spec.sources)):
                    PolicySource(spec, i).load()
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        if any(s.label == spec.label for s in specs):
            raise UsageError(f"two policies are labelled {spec.label!r}; use LABEL=DIR")
        specs.append(spec)
    return specs


def print_table(rows: list[dict], scenarios: list, out=None) -> None:
    """Mean [95 % CI] of the report's main metrics (:data:`experiments.report.writer.MAIN_METRICS`,
    swing-up: ``SWINGUP_MAIN_METRICS``), one line per policy and scenario."""
    from experiments.protocol.aggregate import format_value
    from experiments.report.writer import MAIN_METRICS, SWINGUP_MAIN_METRICS
    from furuta_gym.metrics import METRICS

    out = out or sys.stdout
    cells = {(r["policy"], r["scenario"], r["metric"]): r for r in rows}
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    width = max([14, *(len(p) + 1 for p in policies)])
    for scenario in scenarios:
        print(f"{scenario.name}: {scenario.description}", file=out)
        shown = SWINGUP_MAIN_METRICS if scenario.task == "swingup" else MAIN_METRICS
        header = " ".join(
            f"{m + (' ' + METRICS[m][0] if METRICS[m][0] else ''):>26s}" for m in shown
        )
        print(f"  {'policy':{width}s}{header}", file=out)
        for p in policies:
            if not any((p, scenario.name, m) in cells for m in shown):
                continue  # a policy of another task (experiments.run.rollout.plays)
            line = []
            for m in shown:
                r = cells.get((p, scenario.name, m))
                if r is None:
                    line.append(f"{'':>26s}")
                    continue
                text = (
                    f"{format_value(r['mean'])} [{format_value(r['ci_low'])},"
                    f" {format_value(r['ci_high'])}]"
                )
                line.append(f"{text:>26s}")
            print(f"  {p:{width}s}{' '.join(line)}", file=out)


def run(args: argparse.Namespace) -> int:
    """Run ``furuta evaluate`` with the parsed ``args``; return the exit status."""
    import shlex
    import time

    from experiments.errors import UsageError
    from experiments.protocol.scenarios import resolve_scenarios

    started = time.perf_counter()
    if args.list:
        print(list_scenarios())
        return 0
    if args.list_policies:
        from experiments.run.policies import list_policies

        print(list_policies())
        return 0
    if not args.policy:
        raise UsageError("give at least one --policy (a baseline such as hinf, or a run directory)")
    if args.episodes is not None and args.episodes < 1:
        raise UsageError(f"--episodes must be at least 1, got {args.episodes}")
    from experiments.protocol.scenarios import check_episode_count, load_scenario_file

    try:
        scenarios = resolve_scenarios(args.scenario) if args.scenario else []
        for path in args.scenario_file:
            scenarios += load_scenario_file(path)
        if not scenarios:
            scenarios = resolve_scenarios(["main"])
        check_episode_count(scenarios, args.episodes)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise UsageError(
            f"two scenarios share a name: {sorted(n for n in names if names.count(n) > 1)}"
        )
    specs = parse_policies(args.policy)
    from experiments.cli.common import check_out_dir

    check_out_dir(args.out)  # before the work, not after it

    from experiments.protocol.aggregate import summarize_sets, write_results
    from experiments.run.rollout import evaluate, policy_task, training_mismatches, unplayed

    for label, skipped in unplayed(specs, scenarios).items():
        spec = next(s for s in specs if s.label == label)
        task = "swing-up" if policy_task(spec) == "swingup" else "holding"
        if len(skipped) == len(scenarios):
            raise UsageError(
                f"{label} is a {task} policy and none of the scenarios is of its task: a "
                "swing-up policy (swingup, an agent trained on FurutaSwingUp-v0) plays the "
                "swing-up scenarios, the others the holding and navigation ones"
            )
        print(
            f"furuta evaluate: {label} (a {task} policy) does not play "
            f"{', '.join(skipped)} (another task)",
            file=sys.stderr,
        )

    warnings = training_mismatches(specs, scenarios)
    for w in warnings:
        print(f"furuta evaluate: warning: {w}", file=sys.stderr)
    from experiments.run.executors import executor_from_args

    with executor_from_args(args) as executor:
        sets = evaluate(
            specs, scenarios, args.episodes, progress=not args.no_progress, executor=executor
        )
    rows = summarize_sets(sets, specs, scenarios)
    command = shlex.join(["furuta", *sys.argv[1:]]) if sys.argv else "furuta evaluate"
    paths = write_results(
        args.out,
        sets,
        specs,
        scenarios,
        config={
            "policies": args.policy,
            "scenarios": [s.name for s in scenarios],
            "scenario_files": args.scenario_file,
            "episodes": args.episodes,
        },
        command=command,
        started=started,
        rows=rows,
        warnings=warnings,
    )
    print_table(rows, scenarios)
    for path in paths.values():
        print(f"wrote {path}")
    return 0
