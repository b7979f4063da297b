"""From episodes to results: the summary table and the result files.

:func:`summarize_sets` turns the :class:`experiments.protocol.records.EpisodeSet` of
every (policy source, scenario) into one summary row per policy × scenario ×
metric (statistics of :mod:`experiments.protocol.stats`; the episodes of a learned
policy's training seeds are pooled). :func:`write_results` writes, atomically:

``results.json``
    Everything, with the schema below.
``results.csv``
    The summary rows, one per policy × scenario × metric, with the columns of
    :data:`SUMMARY_COLUMNS` (``seed_means`` joined by ``;``; empty cells for
    undefined values).
``episodes.csv``
    One row per episode played: policy, source (baseline name or run
    directory), train_seed, scenario, episode, seed, steps, and every metric.
``results.md``
    A Markdown table per scenario (rows: policy × metric).

The lean set (``lean=True``: ``furuta compare``, ``furuta leaderboard``) is
results.json without the summary rows, dates or wall time (``"layout": "lean"``,
with ``scoring``), ``episodes.npz`` instead of the CSVs
(:mod:`experiments.protocol.episode_store`) and results.md for the scenarios
outside the robustness families; :func:`read_result_set` reads it back.

A set is one generation: written by one process at a time (the directory's
lock, :func:`furuta_gym.runinfo.directory_lock`), all four files to temporary
files first, then renamed into place together, results.json last with the
SHA-256 of the others (``sha256``; :func:`furuta_gym.runinfo.atomic_write_set`):
a failed write (a full disk) leaves the previous set whole. :func:`check_result_set`
refuses a set whose files come from different writes.

results.json schema (``"schema": "furuta-gym/results/3"``, ``"schema_version": 3``; the
JSON Schema is experiments/report/results.schema.json)::

    {
      "schema": "furuta-gym/results/3",
      "created": "2025-01-01T00:00:00+00:00",   # UTC, ISO 8601
      "command": "furuta evaluate ...",          # the command line
      "wall_time_s": 12.3,                        # of the whole command
      "config": {...},                            # what the command was asked (episodes...)
      "statistics": {"ci": "...", "ci_level": 0.95, "bootstrap_resamples": 2000,
                     "bootstrap_seed": 0, "cvar_fraction": 0.1, "baseline": "hinf"},
      "fairness": "...",                          # the fair-comparison statement
      "warnings": [...],                          # agents evaluated off their training set-up
      "provenance": {"python", "platform", "versions": {...}, "git_commit", "git_dirty"},
      "metrics": {name: {"unit", "description", "worse": "higher"|"lower"}},
      "scenarios": {name: {"name", "description", "env_id", "options", "episodes", "seed",
                           "family", "level", "label", "sensor_levels", "episodes_run"}},
      "policies": {label: {"label", "kind": "baseline"|"agent", "sources": [...],
                           "runs": [{"path", "metadata"}]}},     # runs: agents only
      "summary": [                                # one row per policy × scenario × metric
        {"policy", "kind", "scenario", "family", "level", "metric", "unit", "worse",
         "n", "n_valid", "mean", "ci_low", "ci_high", "cvar10",
         "ratio", "ratio_cvar10",                 # to hinf (swing-up: swingup); null if undefined
         "seed_means", "seed_ci_low", "seed_ci_high", "sources"}
      ],
      "leaderboard": {"rule", "conditions", "entries"},   # holding and nav scenarios
      "swingup_leaderboard": {"rule", "conditions", "entries"},  # if swing-up scenarios
      "files": {"summary_csv": "results.csv", "episodes_csv": "episodes.csv",
                "table": "results.md"}
    }

Undefined numbers (NaN: a metric without a target or press, a ratio to a
baseline mean of 0) are ``null`` in JSON and empty in CSV.
"""

from __future__ import annotations

import csv
import hashlib
import io
import math
import time
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.protocol.scenarios import Scenario
from experiments.protocol.stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CI_LEVEL,
    CVAR_FRACTION,
    TIE_TOLERANCE,
    paired,
    ratio,
    summarize,
    worse_direction,
)
from furuta_gym.metrics import (
    HELD_DEG,
    METRICS,
    NAV_AGREEMENT,
    NAV_BOUND,
    RANGES,
    SETTLING_TIME,
    SURVIVOR_METRICS,
)

__all__ = [
    "BASELINE",
    "FAIRNESS",
    "SCHEMA",
    "SUMMARY_COLUMNS",
    "SWINGUP_BASELINE",
    "add_cvar_ratios",
    "check_result_set",
    "format_value",
    "markdown_tables",
    "portable",
    "read_result_set",
    "summarize_policies",
    "summarize_sets",
    "write_results",
]

SCHEMA = "furuta-gym/results/3"
#: the version of the results.json layout (bumped on any incompatible change)
SCHEMA_VERSION = 3
#: the policy every ratio is taken against
BASELINE = "hinf"
#: the policy the ratios of the swing-up scenarios are taken against
SWINGUP_BASELINE = "swingup"
#: the baselines every policy is compared with, episode by episode, where they were evaluated
#: (swingup plays only the swing-up scenarios, hinf and lqr only the others)
PAIRED_BASELINES = ("hinf", "lqr", "swingup")
FAIRNESS = (
    "Every policy, classical or learned, is evaluated on the same environments: the same "
    "observation (encoder angles, filtered velocity estimates and the command), control "
    "rate, torque limit, sensor and torque noise, measurement delay and plant parameters, "
    "and the same episode seeds (episode i of a scenario is reset with seed base + i), so "
    "the same initial tilts, command schedules, operator targets, parameter draws and noise "
    "sequences."
)
CI_TEXT = (
    "95 % run-level percentile bootstrap of the mean (2000 resamples: training seeds with "
    "replacement, then the episode indices they share; seeded, see experiments.protocol.stats); "
    "for fall, held and navigated rates, the Wilson score interval (joined with the run-level "
    "bootstrap interval for learned policies)"
)
SUMMARY_COLUMNS = (
    "policy",
    "kind",
    "scenario",
    "family",
    "level",
    "metric",
    "unit",
    "worse",
    "n",
    "n_valid",
    "mean",
    "ci_low",
    "ci_high",
    "ci_method",
    "cvar10",
    "ratio",
    "ratio_low",
    "ratio_high",
    "ratio_cvar10",
    "seed_means",
    "seed_ci_low",
    "seed_ci_high",
    "sources",
    *(
        f"vs_{b}_{k}"
        for b in PAIRED_BASELINES
        for k in (
            "n_pairs",
            "diff",
            "diff_low",
            "diff_high",
            "ratio",
            "ratio_low",
            "ratio_high",
            "wins",
            "ties",
            "losses",
            "p_value",
        )
    ),
)


def _matrices(
    sets: Sequence[EpisodeSet], specs: Sequence[PolicySpec]
) -> dict[tuple[str, str], list[EpisodeSet]]:
    """(policy label, scenario) -> its EpisodeSets, in the order of the spec's sources."""
    by_key: dict[tuple[str, str], list[EpisodeSet]] = {}
    for s in sets:
        by_key.setdefault((s.policy, s.scenario), []).append(s)
    order = {spec.label: list(spec.sources) for spec in specs}
    for (label, _), group in by_key.items():
        sources = order.get(label, [])
        group.sort(key=lambda g: sources.index(g.source) if g.source in sources else len(sources))
    return by_key


def reference_baseline(scenario: Scenario) -> str:
    """The baseline a scenario's ratios are taken against: hinf, or swingup on a swing-up one."""
    return SWINGUP_BASELINE if scenario.task == "swingup" else BASELINE


def summarize_sets(
    sets: Sequence[EpisodeSet], specs: Sequence[PolicySpec], scenarios: Sequence[Scenario]
) -> list[dict[str, Any]]:
    """One summary row per policy × scenario × metric (see the module docstring).

    The rows are :func:`summarize_policies`' with ``ratio_cvar10`` filled in
    (:func:`add_cvar_ratios`); ``experiments.pipeline.summary_rows`` computes
    the same rows one job per policy on an executor.

    The episodes of a policy's sources (training seeds) in a scenario form the
    S × n matrix of :mod:`experiments.protocol.stats`. ``paired`` holds the paired
    comparison (:func:`experiments.protocol.stats.paired`) with each of
    :data:`PAIRED_BASELINES` that was evaluated on the scenario; ``ratio``,
    ``ratio_low`` and ``ratio_high`` repeat the paired ratio to the
    scenario's reference (:func:`reference_baseline`: :data:`BASELINE`, or
    :data:`SWINGUP_BASELINE` on a swing-up scenario; None where either has
    no valid episode, e.g. where one of them fell in every episode of a
    survivor-only metric).
    """
    return add_cvar_ratios(summarize_policies(sets, specs, scenarios), scenarios)


def add_cvar_ratios(
    rows: list[dict[str, Any]], scenarios: Sequence[Scenario]
) -> list[dict[str, Any]]:
    """Fill each row's ``ratio_cvar10``: its CVaR over the reference baseline's
    (:func:`reference_baseline`) in the same scenario and metric; returns ``rows``."""
    references = {s.name: reference_baseline(s) for s in scenarios}
    base = {
        (r["scenario"], r["metric"]): r for r in rows if r["policy"] == references[r["scenario"]]
    }
    for r in rows:
        b = base.get((r["scenario"], r["metric"]))
        if b is not None and r["policy"] != references[r["scenario"]]:
            r["ratio_cvar10"] = ratio(r["cvar10"], b["cvar10"])
    return rows


def summarize_policies(
    sets: Sequence[EpisodeSet],
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    only: Sequence[str] | None = None,
) -> list[dict[str, Any]]:
    """The rows of :func:`summarize_sets` of the policies ``only`` (default: all of
    ``specs``), without ``ratio_cvar10`` (which needs the baseline's row)."""
    by_key = _matrices(sets, specs)
    rows: list[dict[str, Any]] = []
    for spec in specs:
        if only is not None and spec.label not in only:
            continue
        for scenario in scenarios:
            group = by_key.get((spec.label, scenario.name))
            if not group:
                continue
            for metric in METRICS:
                values = [g.metrics[metric] for g in group]
                stats = summarize(values, metric)
                comparisons = {}
                for base in PAIRED_BASELINES:
                    other = by_key.get((base, scenario.name))
                    if base == spec.label or not other:
                        continue
                    comparisons[base] = paired(values, [g.metrics[metric] for g in other], metric)
                to_base = comparisons.get(reference_baseline(scenario), {})
                rows.append(
                    {
                        "policy": spec.label,
                        "kind": spec.kind,
                        "scenario": scenario.name,
                        "family": scenario.family,
                        "level": scenario.level,
                        "metric": metric,
                        "unit": METRICS[metric][0],
                        "worse": stats["worse"],
                        "n": stats["n"],
                        "n_valid": stats["n_valid"],
                        "mean": stats["mean"],
                        "ci_low": stats["ci_low"],
                        "ci_high": stats["ci_high"],
                        "ci_method": stats["ci_method"],
                        "cvar10": stats["cvar10"],
                        "ratio": to_base.get("ratio"),
                        "ratio_low": to_base.get("ratio_low"),
                        "ratio_high": to_base.get("ratio_high"),
                        "ratio_cvar10": None,
                        "seed_means": stats.get("seed_means"),
                        "seed_ci_low": stats.get("seed_ci_low"),
                        "seed_ci_high": stats.get("seed_ci_high"),
                        "sources": len(group),
                        "paired": comparisons,
                    }
                )
    return rows


def format_value(value: Any, digits: int = 3) -> str:
    """A number for tables: ``digits`` significant digits, ``-`` when undefined."""
    if value is None:
        return "-"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "-"
        if value == 0:
            return "0"
        return f"{value:.{digits}g}" if abs(value) < 10**digits else f"{value:.0f}"
    return str(value)


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    if isinstance(value, (list, tuple)):
        return ";".join(str(_csv_cell(v)) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _flat(row: dict[str, Any]) -> dict[str, Any]:
    """A summary row with its paired comparisons as ``vs_<baseline>_<field>`` columns."""
    out = {k: v for k, v in row.items() if k != "paired"}
    for base, comparison in (row.get("paired") or {}).items():
        for key, value in comparison.items():
            out[f"vs_{base}_{key}"] = value
    return out


def _csv(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        writer.writerow([_csv_cell(r.get(c)) for c in columns])
    return buf.getvalue()


def _episode_rows(sets: Sequence[EpisodeSet]) -> list[dict[str, Any]]:
    rows = []
    for s in sets:
        for j in range(len(s.episode)):
            row: dict[str, Any] = {
                "policy": s.policy,
                "source": s.source,
                "train_seed": s.train_seed,
                "scenario": s.scenario,
                "episode": int(s.episode[j]),
                "seed": int(s.seed[j]),
                "steps": int(s.steps[j]),
            }
            row.update({m: float(s.metrics[m][j]) for m in METRICS})
            rows.append(row)
    return rows


def markdown_tables(rows: Sequence[dict[str, Any]], scenarios: Sequence[Scenario]) -> str:
    """Per scenario, a table: policy, metric, mean, 95 % CI, CVaR10, ratio to hinf (swingup), n,
    and for a policy of several training seeds each seed's mean and (the worst seed's)."""
    out = []
    for scenario in scenarios:
        chosen = [r for r in rows if r["scenario"] == scenario.name]
        if not chosen:
            continue
        out.append(f"### {scenario.name}\n\n{scenario.description}\n")
        ref = reference_baseline(scenario)
        out.append(
            f"| policy | metric | mean | 95 % CI | CVaR 10 % | ×{ref} | n | per seed (worst) |"
        )
        out.append("| --- | --- | ---: | :---: | ---: | ---: | ---: | ---: |")
        for r in chosen:
            unit = f" ({r['unit']})" if r["unit"] else ""
            ci = f"[{format_value(r['ci_low'])}, {format_value(r['ci_high'])}]"
            n = f"{r['n_valid']}/{r['n']}" if r["n_valid"] != r["n"] else str(r["n"])
            out.append(
                f"| {r['policy']} | {r['metric']}{unit} | {format_value(r['mean'])} | {ci} | "
                f"{format_value(r['cvar10'])} | {format_value(r['ratio'])} | {n} | "
                f"{_per_seed(r)} |"
            )
        out.append("")
    return "\n".join(out)


def _per_seed(row: dict[str, Any]) -> str:
    """A summary row's per-seed means and (the worst, in the metric's worse direction);
    empty for a single source."""
    means = row.get("seed_means") or []
    finite = [m for m in means if m is not None and math.isfinite(m)]
    if len(means) < 2 or not finite:
        return ""
    worst = min(finite) if row["worse"] == "lower" else max(finite)
    return " / ".join(format_value(m, 2) for m in means) + f" ({format_value(worst, 2)})"


def write_results(
    out_dir: str | Path,
    sets: Sequence[EpisodeSet],
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    *,
    config: dict[str, Any],
    command: str,
    started: float,
    rows: list[dict[str, Any]] | None = None,
    warnings: Sequence[str] = (),
    board: list[dict[str, Any]] | None = None,
    swingup_board: list[dict[str, Any]] | None = None,
    lean: bool = False,
    provenance_record: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write results.json, results.csv, episodes.csv and results.md into ``out_dir``
    (``lean``: results.json, episodes.npz and results.md).

    Parameters
    ----------
    out_dir : path
    sets, specs, scenarios
        What was evaluated.
    config : dict
        The command's settings, recorded as ``config``.
    command : str
        The command line.
    started : float
        ``time.perf_counter()`` at the start of the command (for ``wall_time_s``).
    rows : list of dict, optional
        Precomputed :func:`summarize_sets` rows.
    warnings : sequence of str
        Recorded as ``warnings`` (e.g. agents evaluated off their training settings).
    board, swingup_board : list of dict, optional
        Precomputed :func:`experiments.protocol.ranking.rank_policies` entries of the
        holding and navigation scenarios (``leaderboard``) and of the
        swing-up ones (``swingup_leaderboard``, ranked by the swing-up rule;
        written when there are swing-up scenarios).
    lean : bool
        The lean set of ``furuta compare`` and ``furuta leaderboard`` (see
        :data:`LEAN_FILES`): the episodes in
        :data:`experiments.protocol.episode_store.EPISODES_FILE` (metrics as float32:
        pass sets already rounded by
        :func:`experiments.protocol.episode_store.float32_metrics`), no summary rows in
        results.json (computed on demand: :func:`read_result_set`, :func:`summarize_sets`),
        results.md for the scenarios outside the robustness families only, every
        project path relative (:func:`agents.config.portable_path`), and nothing
        that changes from one run to the next (no date, no wall time): the same
        evaluation gives the same bytes.
    provenance_record : dict, optional
        :func:`furuta_gym.runinfo.provenance` as the command started (default: now).

    Returns
    -------
    dict of str -> Path
        ``json``, ``csv``, ``episodes``, ``markdown`` (lean: ``json``, ``episodes``,
        ``markdown``).
    """
    from experiments.protocol.ranking import (
        RANKING_RULE,
        SWINGUP_RANKING_RULE,
        distinct_conditions,
        rank_policies,
        scenarios_by_task,
    )
    from experiments.protocol.scenarios import jsonable
    from furuta_gym.runinfo import (
        atomic_write_set,
        check_output_path,
        deferred_interrupts,
        directory_lock,
        json_text,
        provenance,
        remove_orphan_temp_files,
    )

    out = Path(out_dir)
    rows = summarize_sets(sets, specs, scenarios) if rows is None else rows
    by_task = scenarios_by_task(scenarios)
    if board is None:
        board = rank_policies(sets, specs, by_task["hold"]) if "hold" in by_task else []
    if swingup_board is None and "swingup" in by_task:
        swingup_board = rank_policies(sets, specs, by_task["swingup"], task="swingup")
    run_counts: dict[str, int] = {}
    for s in sets:
        run_counts.setdefault(s.scenario, len(s.episode))
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": command,
        "wall_time_s": time.perf_counter() - started,
        "config": jsonable(config),
        "statistics": {
            "ci": CI_TEXT,
            "ci_level": CI_LEVEL,
            "bootstrap_resamples": BOOTSTRAP_RESAMPLES,
            "bootstrap_seed": BOOTSTRAP_SEED,
            "cvar_fraction": CVAR_FRACTION,
            "seed_ci": "Student-t 95 % interval over the per-training-seed means, clipped to "
            "the metric's range",
            "baseline": BASELINE,
            "swingup_baseline": SWINGUP_BASELINE,
            "paired_baselines": list(PAIRED_BASELINES),
            "paired": "per episode, policy minus baseline over the pairs where both are valid; "
            "run-level bootstrap CI of the mean difference and of the ratio of means; "
            "win/tie/loss in the metric's better direction (ties within "
            f"{TIE_TOLERANCE:g}), two-sided sign test",
            "falls": "holding metrics count a fall's missing horizon at |θ2| = θ2_limit; "
            "tracking and effort metrics are over surviving episodes only (n_valid)",
            "settling_time_s": SETTLING_TIME,
            "held_bound_deg": HELD_DEG,
            "nav_bound_deg": NAV_BOUND,
            "nav_agreement": NAV_AGREEMENT,
            "success": "protocol v3: navigated (held, and with commands the disk following "
            f"them: RMS tracking <= {NAV_BOUND:g} deg with a target, agreement >= "
            f"{NAV_AGREEMENT:g} on pulses; held without commands); swing-up: swung_up",
        },
        "fairness": FAIRNESS,
        "warnings": list(warnings),
        "provenance": provenance() if provenance_record is None else provenance_record,
        "metrics": {
            name: {
                "unit": unit,
                "description": text,
                "worse": worse_direction(name),
                "range": list(RANGES[name])
                if math.isfinite(RANGES[name][1])
                else [RANGES[name][0], None],
                "survivors_only": name in SURVIVOR_METRICS,
            }
            for name, (unit, text) in METRICS.items()
        },
        "scenarios": {
            s.name: {**s.describe(), "episodes_run": run_counts.get(s.name)} for s in scenarios
        },
        "policies": {spec.label: spec.describe() for spec in specs},
        "summary": rows,
        "leaderboard": {
            "rule": RANKING_RULE,
            "conditions": [c.name for c in distinct_conditions(by_task.get("hold", []))],
            "entries": board,
        },
        **(
            {
                "swingup_leaderboard": {
                    "rule": SWINGUP_RANKING_RULE,
                    "conditions": [c.name for c in distinct_conditions(by_task["swingup"])],
                    "entries": swingup_board or [],
                }
            }
            if "swingup" in by_task
            else {}
        ),
        "files": {
            "summary_csv": "results.csv",
            "episodes_csv": "episodes.csv",
            "table": "results.md",
        },
    }
    if lean:
        doc = _lean_doc(doc)
    out.mkdir(parents=True, exist_ok=True)
    table_scenarios = scenarios
    if lean:  # the families' levels: report.md's robustness tables, and on demand
        table_scenarios = [s for s in scenarios if not _family_level(s)]
    markdown = (
        f"# Results\n\n`{command}`\n\n{FAIRNESS}\n\nMean with its {CI_TEXT}; CVaR 10 %: "
        "mean of the worst 10 % of episodes; ×hinf (×swingup on the swing-up scenarios): "
        "mean over the baseline's.\n\n" + markdown_tables(rows, table_scenarios)
    )
    texts: dict[str, tuple[str, str | bytes]]
    if lean:
        from experiments.protocol.episode_store import EPISODES_FILE, episodes_archive

        texts = {
            "episodes": (EPISODES_FILE, episodes_archive(sets, list(METRICS), portable)),
            "markdown": ("results.md", markdown),
        }
    else:
        texts = {
            "csv": ("results.csv", _csv([_flat(r) for r in rows], SUMMARY_COLUMNS)),
            "episodes": ("episodes.csv", _csv(_episode_rows(sets), EPISODE_COLUMNS)),
            "markdown": ("results.md", markdown),
        }
    # One generation: one writer at a time (a lock); the whole set written to temporary
    # files first, then renamed in, results.json last with the SHA-256 of the others (a
    # full disk leaves the previous set as it was: atomic_write_set; check_result_set
    # finds a mixed set).
    for name in (*(name for name, _ in texts.values()), "results.json"):
        check_output_path(out / name)  # before the lock creates the directory
    doc["sha256"] = {
        name: hashlib.sha256(data if isinstance(data, bytes) else data.encode("utf-8")).hexdigest()
        for name, data in texts.values()
    }
    files: dict[str, str | bytes] = {name: data for name, data in texts.values()}
    files["results.json"] = json_text(doc)
    with directory_lock(out, "a result set"), deferred_interrupts():
        remove_orphan_temp_files(out)
        written = atomic_write_set(out, files)
    return {"json": written["results.json"], **{k: written[n] for k, (n, _) in texts.items()}}


#: the files of a lean result set (``write_results(..., lean=True)``), results.json last
LEAN_FILES = ("episodes.npz", "results.md", "results.json")
#: the columns of episodes.csv
EPISODE_COLUMNS = (
    "policy",
    "source",
    "train_seed",
    "scenario",
    "episode",
    "seed",
    "steps",
    *METRICS,
)


def _family_level(scenario: Scenario) -> bool:
    """Whether a scenario is a level of a robustness family (holding or swing-up)."""
    from experiments.protocol.scenarios import SWINGUP_FAMILIES

    swing_levels = {s.name for f in SWINGUP_FAMILIES.values() for s in f.levels}
    return scenario.family is not None or scenario.name in swing_levels


def _lean_doc(doc: dict[str, Any]) -> dict[str, Any]:
    """results.json of a lean set: no summary rows, no date, wall time or git commit (in
    run.json), the scoring's version recorded, and every path inside the project relative
    to it."""
    from furuta_gym import __version__

    out = {k: v for k, v in doc.items() if k not in ("created", "wall_time_s", "summary")}
    # the git commit changes with every commit, the results do not: it is in run.json
    out["provenance"] = {
        k: v
        for k, v in (doc.get("provenance") or {}).items()
        if k not in ("git_commit", "git_dirty")
    }
    out["layout"] = "lean"
    out["scoring"] = {
        "package": "furuta-gym",
        "version": __version__,
        "metrics": list(METRICS),
        "protocol": "v3",
    }
    from experiments.protocol.episode_store import EPISODES_FILE

    out["files"] = {"episodes": EPISODES_FILE, "table": "results.md"}
    return portable(out)


def portable(value: Any) -> Any:
    """``value`` with every string that is an absolute path inside the project made relative
    (:func:`agents.config.portable_path`): a committed result set names no machine's path."""
    from agents.config import PROJECT_ROOT, portable_path

    if isinstance(value, dict):
        return {k: portable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [portable(v) for v in value]
    if isinstance(value, str) and value.startswith("/"):
        try:
            Path(value).resolve().relative_to(PROJECT_ROOT)
        except (ValueError, OSError):
            return value
        return portable_path(value)
    return value


def check_result_set(out_dir: str | Path) -> dict[str, Any]:
    """Read a result set's results.json and check the files it lists are of the same write.

    Raises
    ------
    ValueError
        results.json is missing or malformed, or a side file (results.csv,
        episodes.csv, results.md) is missing or differs from the SHA-256
        results.json records: the set mixes two writes (interrupted, or edited).
    """
    import json

    from furuta_gym.runinfo import sha256

    out = Path(out_dir)
    try:
        doc = json.loads((out / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{out / 'results.json'}: cannot read it ({exc})") from None
    hashes = doc.get("sha256") if isinstance(doc, dict) else None
    if not isinstance(hashes, dict):
        raise ValueError(f"{out / 'results.json'} records no SHA-256 of its files")
    for name, digest in hashes.items():
        path = out / name
        if not path.is_file() or sha256(path) != digest:
            raise ValueError(
                f"{path} is not the file {out / 'results.json'} describes: the result set "
                "mixes two writes (an interrupted one, or an edit)"
            )
    return doc


def read_result_set(
    out_dir: str | Path,
) -> tuple[dict[str, Any], list[EpisodeSet], list[PolicySpec]]:
    """A lean result set (``write_results(..., lean=True)``): its results.json, episodes
    and policies.

    The set is checked first (:func:`check_result_set`). The episodes are the
    float32 metrics of :data:`experiments.protocol.episode_store.EPISODES_FILE`; the
    policies are results.json's, with the sources the episodes name (a path
    recorded relative to the project: where it is in this checkout,
    :func:`agents.config.project_file`). The summary rows are
    ``summarize_sets(sets, specs, scenarios)``.

    Raises
    ------
    ValueError
        Not a lean set, a set mixing two writes, or an archive that does not fit
        its results.json.
    """
    from experiments.protocol.episode_store import EPISODES_FILE, read_episodes

    out = Path(out_dir)
    doc = check_result_set(out)
    if (doc.get("files") or {}).get("episodes") != EPISODES_FILE:
        raise ValueError(f"{out / 'results.json'} is not a lean result set (no {EPISODES_FILE})")
    sets, metrics = read_episodes(out / EPISODES_FILE)
    if metrics != list(METRICS):
        raise ValueError(
            f"{out / EPISODES_FILE} holds the metrics {metrics}, this version scores "
            f"{list(METRICS)}"
        )
    from agents.config import project_file

    def where(source: str) -> str:  # a project path, recorded relative: where it is here
        return str(project_file(source)) if not Path(source).is_absolute() else source

    specs = [
        PolicySpec(str(p["label"]), str(p["kind"]), tuple(where(str(x)) for x in p["sources"]))
        for p in (doc.get("policies") or {}).values()
    ]
    for s in sets:
        s.source = where(s.source)
    known = {(s.label, x) for s in specs for x in s.sources}
    for s in sets:
        if (s.policy, s.source) not in known:
            raise ValueError(
                f"{out / EPISODES_FILE} holds episodes of {s.policy} ({s.source}), which "
                f"{out / 'results.json'} does not list"
            )
    return doc, sets, specs
