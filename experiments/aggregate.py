"""From episodes to results: the summary table and the result files.

:func:`summarize_sets` turns the :class:`experiments.evaluate.EpisodeSet` of
every (policy source, scenario) into one summary row per policy × scenario ×
metric (statistics of :mod:`experiments.stats`; the episodes of a learned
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

A set is one generation: written by one process at a time (the directory's
lock, :func:`furuta_gym.runinfo.directory_lock`), the three side files first,
then results.json with their SHA-256 (``sha256``); :func:`check_result_set`
refuses a set whose files come from different writes.

results.json schema (``"schema": "furuta-gym/results/1"``)::

    {
      "schema": "furuta-gym/results/1",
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
         "ratio", "ratio_cvar10",                 # to the baseline hinf; null if undefined
         "seed_means", "seed_ci_low", "seed_ci_high", "sources"}
      ],
      "files": {"summary_csv": "results.csv", "episodes_csv": "episodes.csv",
                "table": "results.md"}
    }

Undefined numbers (NaN: a metric without a target or press, a ratio to a
baseline mean of 0) are ``null`` in JSON and empty in CSV.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from experiments.evaluate import EpisodeSet, PolicySpec
from experiments.scenarios import Scenario
from experiments.stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CI_LEVEL,
    CVAR_FRACTION,
    ratio,
    summarize,
    worse_direction,
)
from furuta_gym.metrics import METRICS

__all__ = [
    "BASELINE",
    "FAIRNESS",
    "SCHEMA",
    "SUMMARY_COLUMNS",
    "check_result_set",
    "format_value",
    "markdown_tables",
    "summarize_sets",
    "write_results",
]

SCHEMA = "furuta-gym/results/1"
#: the policy every ratio is taken against
BASELINE = "hinf"
FAIRNESS = (
    "Every policy, classical or learned, is evaluated on the same environments: the same "
    "observation (encoder angles, filtered velocity estimates and the command), control "
    "rate, torque limit, sensor and torque noise, measurement delay and plant parameters, "
    "and the same episode seeds (episode i of a scenario is reset with seed base + i), so "
    "the same initial tilts, command schedules, operator targets, parameter draws and noise "
    "sequences."
)
CI_TEXT = (
    "95 % percentile bootstrap of the mean (2000 resamples, numpy default_rng(0)), "
    "stratified by training seed for learned policies (episodes pooled over seeds)"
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
    "cvar10",
    "ratio",
    "ratio_cvar10",
    "seed_means",
    "seed_ci_low",
    "seed_ci_high",
    "sources",
)


def summarize_sets(
    sets: Sequence[EpisodeSet], specs: Sequence[PolicySpec], scenarios: Sequence[Scenario]
) -> list[dict[str, Any]]:
    """One summary row per policy × scenario × metric (see the module docstring).

    The episodes of a policy's sources (training seeds) in a scenario are one
    stratum each. ``ratio`` is the row's mean over the same scenario's and
    metric's mean for :data:`BASELINE` (None if it was not evaluated).
    """
    by_key: dict[tuple[str, str], list[EpisodeSet]] = {}
    for s in sets:
        by_key.setdefault((s.policy, s.scenario), []).append(s)
    rows: list[dict[str, Any]] = []
    for spec in specs:
        for scenario in scenarios:
            group = by_key.get((spec.label, scenario.name))
            if not group:
                continue
            for metric in METRICS:
                stats = summarize([g.metrics[metric] for g in group], metric)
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
                        "cvar10": stats["cvar10"],
                        "ratio": None,
                        "ratio_cvar10": None,
                        "seed_means": stats.get("seed_means"),
                        "seed_ci_low": stats.get("seed_ci_low"),
                        "seed_ci_high": stats.get("seed_ci_high"),
                        "sources": len(group),
                    }
                )
    base = {(r["scenario"], r["metric"]): r for r in rows if r["policy"] == BASELINE}
    for r in rows:
        b = base.get((r["scenario"], r["metric"]))
        if b is not None:
            r["ratio"] = ratio(r["mean"], b["mean"])
            r["ratio_cvar10"] = ratio(r["cvar10"], b["cvar10"])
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
            row = {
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
    """Per scenario, a table: policy, metric, mean, 95 % CI, CVaR10, ratio to hinf, n."""
    out = []
    for scenario in scenarios:
        chosen = [r for r in rows if r["scenario"] == scenario.name]
        if not chosen:
            continue
        out.append(f"### {scenario.name}\n\n{scenario.description}\n")
        out.append("| policy | metric | mean | 95 % CI | CVaR 10 % | ×hinf | n |")
        out.append("| --- | --- | ---: | :---: | ---: | ---: | ---: |")
        for r in chosen:
            unit = f" ({r['unit']})" if r["unit"] else ""
            ci = f"[{format_value(r['ci_low'])}, {format_value(r['ci_high'])}]"
            n = f"{r['n_valid']}/{r['n']}" if r["n_valid"] != r["n"] else str(r["n"])
            out.append(
                f"| {r['policy']} | {r['metric']}{unit} | {format_value(r['mean'])} | {ci} | "
                f"{format_value(r['cvar10'])} | {format_value(r['ratio'])} | {n} |"
            )
        out.append("")
    return "\n".join(out)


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
) -> dict[str, Path]:
    """Write results.json, results.csv, episodes.csv and results.md into ``out_dir``.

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

    Returns
    -------
    dict of str -> Path
        ``json``, ``csv``, ``episodes``, ``markdown``.
    """
    from experiments.scenarios import jsonable
    from furuta_gym.runinfo import (
        atomic_write,
        atomic_write_json,
        deferred_interrupts,
        directory_lock,
        provenance,
        remove_orphan_temp_files,
        sha256,
    )

    out = Path(out_dir)
    rows = summarize_sets(sets, specs, scenarios) if rows is None else rows
    run_counts: dict[str, int] = {}
    for s in sets:
        run_counts.setdefault(s.scenario, len(s.episode))
    doc = {
        "schema": SCHEMA,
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
            "seed_ci": "Student-t 95 % interval over the per-training-seed means",
            "baseline": BASELINE,
        },
        "fairness": FAIRNESS,
        "warnings": list(warnings),
        "provenance": provenance(),
        "metrics": {
            name: {"unit": unit, "description": text, "worse": worse_direction(name)}
            for name, (unit, text) in METRICS.items()
        },
        "scenarios": {
            s.name: {**s.describe(), "episodes_run": run_counts.get(s.name)} for s in scenarios
        },
        "policies": {spec.label: spec.describe() for spec in specs},
        "summary": rows,
        "files": {
            "summary_csv": "results.csv",
            "episodes_csv": "episodes.csv",
            "table": "results.md",
        },
    }
    out.mkdir(parents=True, exist_ok=True)
    texts = {
        "csv": ("results.csv", _csv(rows, SUMMARY_COLUMNS)),
        "episodes": (
            "episodes.csv",
            _csv(
                _episode_rows(sets),
                (
                    "policy",
                    "source",
                    "train_seed",
                    "scenario",
                    "episode",
                    "seed",
                    "steps",
                    *METRICS,
                ),
            ),
        ),
        "markdown": (
            "results.md",
            f"# Results\n\n`{command}`\n\n{FAIRNESS}\n\nMean with its {CI_TEXT}; CVaR 10 %: "
            "mean of the worst 10 % of episodes; ×hinf: mean over the baseline's.\n\n"
            + markdown_tables(rows, scenarios),
        ),
    }
    # One generation: one writer at a time (a lock), the side files first, then
    # results.json with their SHA-256 (check_result_set finds a mixed set).
    with directory_lock(out, "a result set"), deferred_interrupts():
        remove_orphan_temp_files(out)
        paths = {key: atomic_write(out / name, text) for key, (name, text) in texts.items()}
        doc["sha256"] = {name: sha256(out / name) for name, _ in texts.values()}
        paths = {"json": atomic_write_json(out / "results.json", doc), **paths}
    return paths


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
