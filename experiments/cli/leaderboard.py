"""The committed leaderboards, and new policies ranked among them without re-running them.

Without --add: print the holding and navigation board and the swing-up board
that the lean result set in --results (default docs/report, as
``furuta compare --pretrained --out docs/report`` writes it) records.

--add NAME=RUN (repeatable; RUN: a run directory, or DIR,DIR,... for the
training seeds of one agent; a baseline's name): evaluate only the new
policies, on every condition of their task in the committed results (the same
scenarios, seeds and episode counts), then rank them among the committed
entries with the same ranking code (experiments.protocol.ranking) and the same paired
run-level bootstrap as ``furuta compare``: the board is the one a full
``furuta compare`` with those policies added would give. The committed
episodes are read, never played again: evaluation is deterministic, so they
are what a rerun would give.

Before anything is played, the committed conditions are checked against this
version: the scenarios (env options, seeds), the episode counts, the scoring
(package version, metrics) and the bootstrap's settings. If any differs, the
differences are listed and the command exits 1: run ``furuta compare`` to score
every entry again.

--out (default report/leaderboard): the report of every entry, committed and
new (report.md with the boards, the new rows marked, the tables, the
robustness curves of the new entries beside the committed ones; the lean
result files of all of them; a video of each new entry). The new policies'
evaluation shards are kept in OUT/.shards/ until the report is written, so an
interrupted run (Ctrl-C, SIGTERM) leaves no board and replays only the shards
it had not finished.

Examples:
  furuta leaderboard
  furuta leaderboard --add newcomer=agents/pretrained/ppo-residual-lqr-seed1 --jobs 2
  furuta leaderboard --add mine=runs/ppo-FurutaNav-v0-seed0,runs/ppo-FurutaNav-v0-seed1
  furuta leaderboard --add mine=runs/my-agent --out report/mine --results DIR
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

HELP = "print the committed leaderboards, or rank new policies among them (--add)"

#: the committed result set (furuta compare --pretrained --out docs/report)
DEFAULT_RESULTS = "docs/report"
DEFAULT_OUT = "report/leaderboard"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``furuta leaderboard`` to ``parser``."""
    parser.add_argument(
        "--add",
        action="append",
        default=[],
        metavar="NAME=RUN",
        help="a policy to evaluate and rank among the committed entries: NAME=DIR[,DIR...] "
        "(the training seeds of one agent) or a baseline's name; repeatable",
    )
    parser.add_argument(
        "--results",
        default=None,
        metavar="DIR",
        help=f"the committed lean result set (default {DEFAULT_RESULTS} of the project)",
    )
    parser.add_argument(
        "--out", default=None, help=f"report directory of --add (default {DEFAULT_OUT})"
    )
    parser.add_argument("--no-gif", action="store_true", help="no video of the new entries")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    from experiments.run.executors import add_executor_arguments

    add_executor_arguments(parser)


class ConditionsDiffer(RuntimeError):
    """The committed results were scored under other conditions than this version's."""


def _results_dir(given: str | None) -> Path:
    from agents.config import project_file

    return Path(given) if given is not None else project_file(DEFAULT_RESULTS)


def _roundtrip(value: Any) -> Any:
    from furuta_gym.runinfo import json_text

    return json.loads(json_text(value))


def condition_differences(doc: dict[str, Any]) -> tuple[list[str], list[Any]]:
    """What differs between the conditions of a lean results.json and this version's, and
    the committed scenarios (this version's objects, in order).

    Compared: each scenario's definition (:meth:`Scenario.describe`: env, options,
    seeds) and episode count, the scoring (package version, metrics), and the
    bootstrap's resamples, seed and level.
    """
    from experiments.protocol.scenarios import get_scenario
    from experiments.protocol.stats import BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, CI_LEVEL
    from furuta_gym import __version__
    from furuta_gym.metrics import METRICS

    differ: list[str] = []
    scoring = doc.get("scoring") or {}
    if scoring.get("version") != __version__:
        differ.append(
            f"scored by furuta-gym {scoring.get('version')}, this is furuta-gym {__version__}"
        )
    if scoring.get("metrics") != list(METRICS):
        differ.append(f"metrics {scoring.get('metrics')}, this version scores {list(METRICS)}")
    stats = doc.get("statistics") or {}
    for key, value in (
        ("bootstrap_resamples", BOOTSTRAP_RESAMPLES),
        ("bootstrap_seed", BOOTSTRAP_SEED),
        ("ci_level", CI_LEVEL),
    ):
        if stats.get(key) != value:
            differ.append(f"statistics {key} {stats.get(key)!r}, this version uses {value!r}")
    episodes = (doc.get("config") or {}).get("episodes")
    scenarios = []
    for name, recorded in (doc.get("scenarios") or {}).items():
        try:
            scenario = get_scenario(name)
        except ValueError:
            differ.append(f"scenario {name}: not a scenario of this version")
            continue
        scenarios.append(scenario)
        mine = _roundtrip(scenario.describe())
        theirs = {k: v for k, v in recorded.items() if k != "episodes_run"}
        for key in sorted(set(mine) | set(theirs)):
            if mine.get(key) != theirs.get(key):
                differ.append(
                    f"scenario {name}: {key} {theirs.get(key)!r} committed, {mine.get(key)!r} here"
                )
        wanted = scenario.episodes if episodes is None else episodes
        if recorded.get("episodes_run") != wanted:
            differ.append(
                f"scenario {name}: {recorded.get('episodes_run')} episodes committed, {wanted} here"
            )
    return differ, scenarios


def run(args: argparse.Namespace) -> int:
    """Run ``furuta leaderboard`` with the parsed ``args``; return the exit status."""
    from experiments.errors import UsageError
    from experiments.pipeline import print_boards
    from experiments.protocol.aggregate import read_result_set

    results = _results_dir(args.results)
    try:
        doc, sets, specs = read_result_set(results)
    except ValueError as exc:
        print(f"furuta leaderboard: error: {exc}", file=sys.stderr)
        print(
            "  (furuta compare --pretrained --out DIR writes a result set to rank against)",
            file=sys.stderr,
        )
        return 1
    if not args.add:
        n = len(doc.get("scenarios") or {})
        print(f"committed results: {results}/ ({len(specs)} policies, {n} scenarios)")
        print_boards(
            (doc.get("leaderboard") or {}).get("entries") or [],
            (doc.get("swingup_leaderboard") or {}).get("entries") or [],
        )
        return 0

    from experiments.cli.evaluate import parse_policies

    started = time.perf_counter()
    new = parse_policies(args.add)  # a bad RUN: the loader's one line, exit 2
    committed = {s.label for s in specs}
    for spec in new:
        if spec.label in committed:
            raise UsageError(
                f"--add {spec.label}: a committed entry is called {spec.label!r}; "
                "pick another NAME (NAME=RUN)"
            )
    differ, scenarios = condition_differences(doc)
    if differ:
        print(
            f"furuta leaderboard: error: the committed results in {results}/ were scored "
            "under other conditions than this version's:",
            file=sys.stderr,
        )
        for line in differ:
            print(f"  {line}", file=sys.stderr)
        print(
            "  run `furuta compare` (e.g. furuta compare --pretrained --policy NAME=RUN) to "
            "score every entry again",
            file=sys.stderr,
        )
        return 1
    from experiments.run.rollout import plays, policy_task

    for spec in new:
        if not any(plays(spec, s) for s in scenarios):
            task = "swing-up" if policy_task(spec) == "swingup" else "holding"
            raise UsageError(
                f"--add {spec.label}: a {task} policy, and the committed results have no "
                "scenario of its task"
            )
    out = Path(args.out or DEFAULT_OUT)
    if out.resolve() == results.resolve():
        raise UsageError(f"--out {out}: that is the committed result set; pick another --out")
    from experiments.cli.common import check_out_dir

    check_out_dir(out)
    from experiments.run.executors import executor_from_args

    with executor_from_args(args) as executor:
        board, swing_board = add_to_board(
            doc,
            sets,
            specs,
            scenarios,
            new,
            out=out,
            executor=executor,
            progress=not args.no_progress,
            gifs=not args.no_gif,
            command=_command(args),
            started=started,
        )
    marked = {s.label for s in new}
    print_boards(board, swing_board, marked)
    print(f"wrote {out / 'report.md'}")
    print(f"wall time {time.perf_counter() - started:.0f} s")
    return 0


def _command(args: argparse.Namespace) -> str:
    import shlex

    from experiments.cli.common import furuta_command_line

    default = shlex.join(["furuta", "leaderboard", *(f"--add={a}" for a in args.add)])
    return furuta_command_line() or default


def add_to_board(
    doc: dict[str, Any],
    sets: list[Any],
    specs: list[Any],
    scenarios: list[Any],
    new: list[Any],
    *,
    out: Path,
    executor: Any = None,
    progress: bool = True,
    gifs: bool = True,
    command: str = "furuta leaderboard",
    started: float | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Evaluate the ``new`` PolicySpecs on ``scenarios``, rank them among the committed
    ``sets``/``specs`` and write the report to ``out``; returns the two boards.

    The new policies' episodes are played as ``furuta compare`` plays them
    (:func:`experiments.run.rollout.evaluate`, the same shards, kept in
    ``out/.shards`` until the report is written), their metrics rounded to
    float32 like the committed ones (:func:`experiments.protocol.episode_store.float32_metrics`);
    the boards are :func:`experiments.report.writer.leaderboard` of every entry.
    """
    from experiments.pipeline import SHARDS_DIR, play_for_report, summary_rows
    from experiments.report.writer import leaderboard, write_report
    from experiments.run.rollout import training_mismatches
    from experiments.run.shard_cache import ShardCache
    from furuta_gym.runinfo import provenance

    started = time.perf_counter() if started is None else started
    prov = provenance()  # the code's git state, before the report files are replaced
    episodes = (doc.get("config") or {}).get("episodes")
    cache = ShardCache(out / SHARDS_DIR)
    from experiments.run.rollout import plays

    played_here = sum(any(plays(spec, s) for spec in new) for s in scenarios)
    print(
        f"evaluation: {', '.join(s.label for s in new)} on the {played_here} committed "
        f"scenarios of their task ({len(specs)} committed entries, not played again)"
    )
    warnings = training_mismatches(new, scenarios)
    for w in warnings:
        print(f"  warning: {w}")
    played = play_for_report(
        new, scenarios, episodes, cache=cache, executor=executor, progress=progress
    )
    all_sets = [*sets, *played]
    all_specs = [*specs, *new]
    # No stale board beside the new files while they are written: report.md and the
    # result set go last, each atomically (an interrupt before leaves no board at all).
    for name in ("report.md", "results.json"):
        (out / name).unlink(missing_ok=True)
    rows = summary_rows(all_sets, all_specs, scenarios, executor, progress)
    board = leaderboard(rows, all_specs, sets=all_sets, scenarios=scenarios)
    swing_board = leaderboard(rows, all_specs, sets=all_sets, scenarios=scenarios, task="swingup")
    config = {
        **(doc.get("config") or {}),
        "leaderboard": {
            "committed": str(doc.get("command")),
            "added": [s.describe() for s in new],
        },
    }
    write_report(
        out,
        sets=all_sets,
        specs=all_specs,
        scenarios=scenarios,
        rows=rows,
        command=command,
        started=started,
        config=config,
        design=(doc.get("config") or {}).get("design"),
        runs=[],
        gifs=gifs,
        video_policies="marked",
        progress=progress,
        warnings=[*(doc.get("warnings") or []), *warnings],
        lean=True,
        marked=[s.label for s in new],
        boards=(board, swing_board),
        provenance_record=prov,
    )
    cache.clear()  # the report holds everything now
    return board, swing_board
