"""The comparison report: leaderboard, tables, figures and episode GIFs.

:func:`write_report` fills a directory (``report/`` for ``furuta compare``)::

    report.md                 the report (leaderboard, tables, figures, provenance)
    results.json, results.csv, episodes.csv, results.md
                              the results (experiments.protocol.aggregate; schema there);
                              lean (furuta compare, furuta leaderboard): results.json,
                              episodes.npz, results.md, and run.json (date, wall time)
    timeseries_pulses.png     figs. 8-13 in simulation on the pulse train: θ2, θ1 with the
                              command, torque, w with the observer's ŵ1, ŵ3; the baseline
                              and the best agent overlaid (episode 0)
    timeseries_operator.png   the same on the operator scenario (θ1 with its target)
    bars.png                  main metrics per policy: mean, 95 % CI, CVaR 10 %
    robustness_<metric>.png   metric against each family's level, one line per policy
    breaking_points.png       where each policy breaks: success rate per level and family
                              (navigated on FurutaNav-v0, held on holding-only scenarios)
    episode_<policy>.gif      one operator episode (episode 0) per policy, rendered
                              from render_mode "rgb_array" (an agent: its median seed)
    episode_<policy>.mp4      the same frames as an H.264 video (linked from report.md)

Leaderboard order (:func:`leaderboard`): the ranking rule of
:mod:`experiments.protocol.ranking` (protocol v3: falls, then navigated, i.e. held
and following the commands, then tracking, then steady θ2, each distinct
condition once, ties where the run-level bootstrap does not separate
neighbours). Every leaderboard and main-scenario table gives an agent's
success rate per training seed and its worst seed's beside the pooled
value, and the "Seeds" section flags a seed more than
:data:`SEED_FLAG_RATIO` (1.5×) worse than its median sibling
(:func:`seed_flags`). The best agent is the first learned policy in
that order. An agent's figures and GIF show its *median* training seed
(:func:`median_source`: the middle of its seeds sorted by
:func:`furuta_gym.metrics.protocol_score` on ``operator``), not its best.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.protocol.aggregate import (
    BASELINE,
    CI_TEXT,
    FAIRNESS,
    SCHEMA,
    SWINGUP_BASELINE,
    format_value,
)
from experiments.protocol.scenarios import Scenario
from experiments.report.figures import (
    MAIN_METRICS,
    PARTS,
    ROBUSTNESS_METRICS,
    SWINGUP_MAIN_METRICS,
    SWINGUP_ROBUSTNESS_METRICS,
    TRACE_SCENARIOS,
    Comparison,
    ReportSection,
    draw,
    median_source,
    part_of,
    plan_figures,
    render_episode,
    render_gif,
    report_sections,
)
from experiments.run.rollout import EpisodeSet, PolicySpec, scenario_task
from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = [
    "MAIN_METRICS",
    "ROBUSTNESS_METRICS",
    "SWINGUP_MAIN_METRICS",
    "SWINGUP_ROBUSTNESS_METRICS",
    "TRACE_SCENARIOS",
    "ReportRecord",
    "certificate_section",
    "leaderboard",
    "median_source",
    "render_episode",
    "render_gif",
    "seed_flags",
    "write_report",
]

#: (scenario, metric) columns of the leaderboard, when evaluated
LEADERBOARD_COLUMNS = (
    ("hold", "held"),
    ("hold", "steady_rms_theta2"),
    ("pulses", "steady_max_theta2"),
    ("pulses", "agreement"),
    ("pulses", "navigated"),
    ("operator", "fell"),
    ("operator", "held"),
    ("operator", "navigated"),
    ("operator", "rms_tracking"),
    ("operator", "rms_torque"),
    ("montecarlo", "fell"),
    ("montecarlo", "held"),
    ("montecarlo", "navigated"),
)
#: (scenario, metric) columns of the swing-up leaderboard, when evaluated
SWINGUP_LEADERBOARD_COLUMNS = (
    ("swingup", "time_to_upright"),
    ("swingup", "max_theta1"),
    ("swingup", "work"),
    ("swingup", "rms_torque"),
    ("swingup-montecarlo", "swung_up"),
    ("swingup-montecarlo", "fell"),
)


def _cells(rows: Sequence[Mapping[str, Any]]) -> dict[tuple[str, str, str], Mapping[str, Any]]:
    return {(r["policy"], r["scenario"], r["metric"]): r for r in rows}


def leaderboard(
    rows: Sequence[Mapping[str, Any]],
    specs: Sequence[PolicySpec],
    *,
    sets: Sequence[EpisodeSet],
    scenarios: Sequence[Scenario],
    task: Task = "hold",
) -> list[dict[str, Any]]:
    """The policies in leaderboard order (:func:`experiments.protocol.ranking.rank_policies`).

    ``task``: ``"hold"`` ranks the holding and navigation scenarios among
    ``scenarios`` by the holding rule, ``"swingup"`` the swing-up ones by
    the swing-up rule. Each entry of the ranking also gets ``columns``: the
    summary row of each evaluated (scenario, metric) of
    :data:`LEADERBOARD_COLUMNS` (swing-up: :data:`SWINGUP_LEADERBOARD_COLUMNS`).
    """
    from experiments.protocol.ranking import rank_policies, scenarios_by_task

    cells = _cells(rows)
    chosen = scenarios_by_task(scenarios).get("swingup" if task == "swingup" else "hold", [])
    if not chosen:
        return []
    board = rank_policies(sets, specs, chosen, task=task)
    columns = SWINGUP_LEADERBOARD_COLUMNS if task == "swingup" else LEADERBOARD_COLUMNS
    for e in board:
        e["columns"] = {
            (s, m): cells[(e["policy"], s, m)] for s, m in columns if (e["policy"], s, m) in cells
        }
    return board


def _md_table(header: Sequence[str], lines: Sequence[Sequence[str]], align: str = "") -> str:
    out = ["| " + " | ".join(header) + " |"]
    out.append("| " + " | ".join(align or ["---"] * len(header)) + " |")
    out += ["| " + " | ".join(line) + " |" for line in lines]
    return "\n".join(out)


def _cell(r: Mapping[str, Any] | None, ci: bool = True, ratio: bool = False) -> str:
    """``mean [CI]``, ``×ratio [CI]`` to hinf (paired), and ``(valid/n)`` when some are missing."""
    if r is None:
        return ""
    counts = f" ({r['n_valid']}/{r['n']})" if r.get("n_valid", r.get("n")) != r.get("n") else ""
    if r["mean"] is None or not math.isfinite(r["mean"]):
        return "n/a" + counts
    text = format_value(r["mean"])
    if ci and r["ci_low"] is not None and r["mean"] is not None:
        text += f" [{format_value(r['ci_low'])}, {format_value(r['ci_high'])}]"
    if ratio and r["policy"] != BASELINE and r.get("ratio") is not None:
        text += f" ×{format_value(r['ratio'], 2)}"
        if r.get("ratio_low") is not None:
            text += f" [{format_value(r['ratio_low'], 2)}, {format_value(r['ratio_high'], 2)}]"
    return text + counts


def _metric_label(metric: str) -> str:
    from furuta_gym.metrics import METRICS

    unit = METRICS[metric][0]
    return f"{metric} ({unit})" if unit else metric


@dataclass(frozen=True)
class ReportRecord:
    """What the command records in report.md beside the comparison.

    Attributes
    ----------
    command : str
        The command line.
    config : mapping
        The command's settings.
    design : mapping or None
        The H∞ design (``K``, ``gamma``, ``hinf_norm``, ``paper_K``, ``paper_K_norm``).
    runs : tuple of mapping
        The agent runs (``algo``, ``seed``, ``path``, ``action``, ``timesteps``, ``wall_time_s``).
    warnings : tuple of str
        Agents evaluated off their training set-up.
    provenance : mapping
        :func:`furuta_gym.runinfo.provenance` as the command started.
    lean : bool
        The lean result set (the date, the wall time and the git commit in run.json, not
        in report.md).
    marked : tuple of str
        Policies marked "new" on the leaderboards.
    """

    command: str
    config: Mapping[str, Any]
    design: Mapping[str, Any] | None
    runs: tuple[Mapping[str, Any], ...]
    warnings: tuple[str, ...]
    provenance: Mapping[str, Any]
    lean: bool = False
    marked: tuple[str, ...] = ()


def write_report(
    out_dir: str | Path,
    *,
    sets: Sequence[EpisodeSet],
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    rows: list[dict[str, Any]],
    command: str,
    started: float,
    config: Mapping[str, Any],
    design: Mapping[str, Any] | None = None,
    runs: Sequence[Mapping[str, Any]] = (),
    gifs: bool = True,
    video_policies: str = "all",
    progress: bool = True,
    warnings: Sequence[str] = (),
    certificates: tuple[Sequence[Mapping[str, Any]], Mapping[str, Any]] | None = None,
    lean: bool = False,
    marked: Sequence[str] = (),
    boards: tuple[list[dict[str, Any]], list[dict[str, Any]]] | None = None,
    provenance_record: Mapping[str, Any] | None = None,
) -> dict[str, Path]:
    """Write the report directory (see the module docstring); returns the files by name.

    The figures are planned by :func:`experiments.report.figures.plan_figures` (one
    typed task per figure, for each part of the report: holding, swing-up) and drawn
    by their kind's renderer (:data:`experiments.report.figures.RENDERERS`).

    Parameters
    ----------
    out_dir : path
    sets, specs, scenarios, rows
        The evaluation (episode sets with episode 0's traces kept, and the
        :func:`experiments.protocol.aggregate.summarize_sets` rows).
    command : str
        The command line.
    started : float
        ``time.perf_counter()`` when the command started.
    config : mapping
        The command's settings (recorded in results.json and report.md).
    design : mapping, optional
        The H∞ design (``K``, ``gamma``, ``hinf_norm``, ``paper_K``, ``paper_K_norm``).
    runs : sequence of mapping
        The agent runs (``algo``, ``seed``, ``path``, ``action``: trained/reused/resumed,
        ``timesteps``, ``wall_time_s``).
    gifs : bool
        Render one GIF (and MP4) per policy.
    video_policies : {"all", "key", "marked"}
        With ``gifs``: every policy's video, or (``"key"``, ``furuta compare --quick``)
        only hinf's and the best agents' (of the holding and of the swing-up leaderboard),
        or (``"marked"``, ``furuta leaderboard --add``) only the ``marked`` policies'.
    progress : bool
        Progress bar over the figures and GIFs.
    warnings : sequence of str
        Listed in the report and results.json (agents evaluated off their training set-up).
    certificates : (records, roa_maps), optional
        :func:`experiments.certify.certificates.certify_specs`'s output: the "Linear certificate"
        section, certificates.json and roa.png.
    lean : bool
        The lean result set (``furuta compare``, ``furuta leaderboard``:
        :func:`experiments.protocol.aggregate.write_results`' ``lean``); report.md and
        certificates.json then hold nothing that changes between two runs of the same
        evaluation (no date, wall time or git commit: those go to run.json, outside the
        result set; project paths relative).
    marked : sequence of str
        Policies marked "new" on the leaderboards (``furuta leaderboard --add``).
    boards : (board, swing-up board), optional
        The :func:`leaderboard` entries, when the caller has them already.
    provenance_record : mapping, optional
        :func:`furuta_gym.runinfo.provenance` as the command started (default: now).
        Taken before the report directory is written, the git state it records is the
        code's, not that of the report files being replaced.
    """
    from tqdm.auto import tqdm

    from experiments.protocol.aggregate import write_results
    from furuta_gym.runinfo import atomic_write, provenance

    out = Path(out_dir)
    prov = dict(provenance_record) if provenance_record is not None else provenance()
    comparison = Comparison(tuple(sets), tuple(specs), tuple(scenarios), tuple(rows))
    if boards is None:
        boards = (
            leaderboard(rows, specs, sets=sets, scenarios=scenarios, task=HOLD),
            leaderboard(rows, specs, sets=sets, scenarios=scenarios, task=SWINGUP),
        )
    sections = report_sections(comparison, boards)  # one per part of PARTS: hold, swing-up
    plan = plan_figures(comparison, sections, gifs=gifs, videos=video_policies, marked=marked)
    paths: dict[str, Path] = {}
    for task in tqdm(plan, desc="report", unit="file", disable=not progress):
        paths.update(draw(task, comparison, out))

    wall = time.perf_counter() - started
    board, swing_board = boards
    result_paths = write_results(
        out,
        sets,
        specs,
        scenarios,
        config={**config, "design": design, "runs": list(runs)},
        command=command,
        started=started,
        rows=rows,
        warnings=warnings,
        board=[{k: v for k, v in e.items() if k != "columns"} for e in board],
        swingup_board=[{k: v for k, v in e.items() if k != "columns"} for e in swing_board],
        lean=lean,
        provenance_record=prov,
    )
    paths.update({f"results_{k}": v for k, v in result_paths.items()})
    cert_md = (
        [] if certificates is None else _write_certificates(out, certificates, rows, paths, lean)
    )
    record = ReportRecord(
        command, config, design, tuple(runs), tuple(warnings), prov, lean, tuple(marked)
    )
    text = _report_text(comparison, sections, record, figures=paths, wall=wall)
    if cert_md:
        text = text.rstrip("\n") + "\n\n" + "\n".join(cert_md)
    training, curves = training_section(specs, out)
    if curves is not None:
        paths["learning_curves"] = curves
    if lean:  # what changes from one run to the next: beside the result set, not in it
        paths["run"] = _write_run_record(out, command, started, prov)
    paths["report"] = atomic_write(out / "report.md", text + training)
    return paths


def _write_certificates(
    out: Path,
    certificates: tuple[Sequence[Mapping[str, Any]], Mapping[str, Any]],
    rows: Sequence[Mapping[str, Any]],
    paths: dict[str, Path],
    lean: bool,
) -> list[str]:
    """certificates.json and roa.png into ``out`` (added to ``paths``; ``lean``: project
    paths relative); returns the "Linear certificate" section."""
    from experiments.report.plots import plot_roa
    from furuta_gym.runinfo import atomic_write_json

    records, roa_maps = certificates
    if roa_maps:
        paths["roa.png"] = plot_roa(roa_maps, out / "roa.png")
    certs = {
        "certificates": list(records),
        "roa": {k: v.as_dict() for k, v in roa_maps.items()},
    }
    if lean:  # no machine's path in a committed file
        from experiments.protocol.aggregate import portable

        certs = portable(certs)
    paths["certificates"] = atomic_write_json(out / "certificates.json", certs)
    return certificate_section(records, rows, "roa.png" if roa_maps else None)


def _write_run_record(
    out: Path, command: str, started: float, provenance: Mapping[str, Any]
) -> Path:
    """run.json: the date, the wall time and the git commit of the run (outside the lean
    result set)."""
    from datetime import datetime, timezone

    from furuta_gym.runinfo import atomic_write_json

    return atomic_write_json(
        out / "run.json",
        {
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": command,
            "wall_time_s": round(time.perf_counter() - started, 1),
            "git_commit": provenance.get("git_commit"),
            "git_dirty": provenance.get("git_dirty"),
        },
    )


def _report_text(
    comparison: Comparison,
    sections: Sequence[ReportSection],
    record: ReportRecord,
    *,
    figures: Mapping[str, Path],
    wall: float,
) -> str:
    """report.md (the certificate and training sections aside): each part of the report
    from its :class:`~experiments.report.figures.ReportSection`, in :data:`PARTS` order."""
    names = [s.name for s in comparison.scenarios]
    md = _header_text(record, wall)
    for section in sections:
        board = list(section.board)
        if record.marked:
            board = [{**e, "new": e["policy"] in record.marked} for e in board]
        if board:
            md += _BOARD_SECTIONS[section.part.task](board, names)
    md += _seeds_section(comparison.rows, comparison.specs, comparison.scenarios)
    md += _policies_text(comparison.specs, record)
    md += _main_scenarios_text(comparison)
    for section in sections:
        if section.families:
            md += _ROBUSTNESS_SECTIONS[section.part.task](comparison, section, figures)
    md += _figures_text(sections, figures)
    md += _files_text(record)
    return "\n".join(md)


def _header_text(record: ReportRecord, wall: float) -> list[str]:
    """The title, the command and its provenance, the fair comparison, the warnings and
    the new entries."""
    prov = record.provenance
    md: list[str] = ["# furuta-gym: learned policies against the H∞ baseline", ""]
    md += [
        f"Command: `{record.command}`  ",
        "Wall time, date and git commit: in `run.json` (kept out of the result files and "
        "this report, which a rerun of the same evaluation writes byte for byte the same)  "
        if record.lean
        else f"Wall time: {wall:.0f} s ({wall / 60:.1f} min), figures and GIFs included  ",
        ""
        if record.lean
        else f"Git commit: `{prov.get('git_commit')}`"
        + (" (uncommitted changes)" if prov.get("git_dirty") else "")
        + "; ",
    ]
    md[-1] += f"Python {prov.get('python')} on {prov.get('platform')}"
    md.append("")
    if record.config.get("quick"):
        md += [
            "> **Quick run** (`--quick`): tiny training budgets, few episodes and a subset of",
            "> the scenarios, to check the pipeline end to end. The agents are barely trained;",
            "> do not read these numbers as the comparison. Run `furuta compare` for that.",
            "",
        ]
    md += ["## Fair comparison", "", FAIRNESS, ""]
    md += [
        "Episode i of a scenario is reset with seed base + i (the bases are far from every "
        "training seed); a learned policy is evaluated from the safe policy format "
        "(`policy.json` + `policy.pt` of the run or shipped agent named under Policies) with "
        "its frozen normalization statistics, deterministic actions.",
        "",
    ]
    if record.warnings:
        md += ["**Agents evaluated off their training set-up:**", ""]
        md += [f"* {w}" for w in record.warnings] + [""]
    if record.marked:
        md += [
            "New entries (`furuta leaderboard --add`), marked **new**: "
            + ", ".join(f"`{m}`" for m in record.marked)
            + "; evaluated on the committed conditions and ranked among the committed "
            "entries by the same rule and the same paired bootstrap.",
            "",
        ]
    return md


def _policies_text(specs: Sequence[PolicySpec], record: ReportRecord) -> list[str]:
    """The "Policies" section: each policy, the H∞ design and the agent runs."""
    from experiments.run.policies import BASELINES

    md = ["## Policies", ""]
    for spec in specs:
        if spec.kind == "baseline":
            md.append(f"* `{spec.label}`: {BASELINES[spec.label][1]}")
        else:
            few = " (fewer than 3 training seeds)" if len(spec.sources) < 3 else ""
            md.append(
                f"* `{spec.label}`: {len(spec.sources)} training seed(s){few}, episodes pooled: "
                + ", ".join(f"`{_shown_path(s)}`" for s in spec.sources)
            )
    md.append("")
    design = record.design
    if design:
        K = ", ".join(f"{k:.4f}" for k in np.ravel(design["K"]))
        md += [
            "### H∞ design (Theorem 1, LMI (13), on the published model of section 5.2)",
            "",
            f"* synthesized: K = [{K}], certified γ = {design['gamma']:.4f} "
            f"(paper: γ = 4.9139), closed-loop ‖T_zω‖∞ = {design['hinf_norm']:.4f}",
            f"* the paper's K = [{', '.join(f'{k:.4f}' for k in np.ravel(design['paper_K']))}]: "
            "closed-loop "
            f"‖T_zω‖∞ = {design['paper_K_norm']:.4f} ≤ 4.9139. The `hinf` baseline is the paper's "
            "controller (16) with this K.",
            "",
        ]
    if record.runs:
        md += ["### Agent runs", ""]
        md.append(
            _md_table(
                ["algo", "seed", "timesteps", "training wall time (s)", "run", "this command"],
                [
                    [
                        str(r["algo"]),
                        str(r["seed"]),
                        str(r.get("timesteps")),
                        format_value(r.get("wall_time_s")),
                        f"`{r['path']}`",
                        str(r["action"]),
                    ]
                    for r in record.runs
                ],
            )
        )
        md.append("")
    return md


def _main_scenarios_text(comparison: Comparison) -> list[str]:
    """The "Main scenarios" section: one table per scenario outside the robustness
    families, of its task's main metrics."""
    cells = _cells(comparison.rows)
    specs = comparison.specs
    md = ["## Main scenarios", ""]
    md += [
        f"Mean with its {CI_TEXT}; CVaR: mean of the worst 10 % of episodes (the highest "
        "values, or the lowest for uptime and agreement).",
        "",
    ]
    levels = {s.name for part in PARTS for f in part.families for s in f.levels}
    seeded = any(len(spec.sources) > 1 and spec.kind != "baseline" for spec in specs)
    for s in comparison.scenarios:
        if s.family is not None or s.name in levels:
            continue  # the families' levels: the robustness sections
        md += [
            f"### {s.name}",
            "",
            f"{s.description}; {_episodes(comparison.rows, s.name)} episodes.",
            "",
        ]
        metrics = part_of(scenario_task(s)).main_metrics
        success = _success_metric(s)
        header = ["policy"] + [_metric_label(m) for m in metrics]
        header += [f"{success} per seed (worst)"] if seeded else []
        lines = []
        for spec in specs:
            if not any((spec.label, s.name, m) in cells for m in metrics):
                continue  # a policy of the other task (experiments.run.rollout.plays)
            line = [spec.label]
            for m in metrics:
                r = cells.get((spec.label, s.name, m))
                text = _cell(r)
                if r is not None and r["cvar10"] is not None and text != "n/a":
                    text += f"; CVaR {format_value(r['cvar10'])}"
                line.append(text)
            if seeded:
                r = cells.get((spec.label, s.name, success))
                line.append(_seeds_text(r.get("seed_means") if r else None))
            lines.append(line)
        md += [_md_table(header, lines), ""]
    return md


def _figures_text(sections: Sequence[ReportSection], figures: Mapping[str, Path]) -> list[str]:
    """The "Figures" section: each part's best agent, the time series and bar charts
    drawn, the videos."""
    md = ["## Figures", ""]
    for section in sections:
        if section.best is not None and section.best_source is not None:
            adjective = section.part.adjective
            md += [
                f"Best {adjective}agent (the first agent of the {adjective}leaderboard): "
                f"`{section.best.label}`, shown with its median training seed's run "
                f"`{_shown_path(section.best_source)}` ({section.part.median_note}).",
                "",
            ]
    captions = [(f"timeseries_{n}.png", c) for s in sections for n, c in s.part.traces]
    captions += [(s.part.bars_file, s.part.bars_caption) for s in sections]
    for name, caption in captions:
        if name in figures:
            md += [f"**{caption}**", "", f"![{caption}]({name})", ""]
    gif_names = [n for n in figures if n.endswith(".gif")]
    if gif_names:
        first, *others = sections
        also = "".join(
            f"; the {s.part.adjective}policies: of `{s.video_scenario.name}`"
            for s in others
            if s.has_scenarios and s.video_scenario is not first.video_scenario
        )
        md += [
            f"Episode 0 of `{first.video_scenario.name}` per policy{also} (rendered, real time; "
            "an agent: its median training seed):",
            "",
        ]
        md += [" ".join(f"![{n}]({n})" for n in gif_names), ""]
    mp4_names = [n for n in figures if n.endswith(".mp4")]
    if mp4_names:
        links = ", ".join(
            f"[{n.removeprefix('episode_').removesuffix('.mp4')}]({n})" for n in mp4_names
        )
        md += [f"The same episodes as MP4 videos (H.264, real time): {links}.", ""]
    return md


def _files_text(record: ReportRecord) -> list[str]:
    """The "Files" section: what each result file holds, and the versions."""
    md = ["## Files", ""]
    if record.lean:
        md += [
            "* `results.json`: the summary (config, provenance, the scoring's version, "
            "scenarios with their env options and seeds, policies with their runs' metadata, "
            f"the leaderboards); schema `{SCHEMA}`, documented in "
            "`experiments/protocol/aggregate.py` and checked by "
            "`experiments/report/results.schema.json`.",
            "* `episodes.npz`: one row per policy source × scenario × episode (policy, source, "
            "train_seed, scenario, episode, seed, steps, every metric as float32), "
            "`experiments/protocol/episode_store.py`. The summary rows and paired comparisons "
            "of every policy × scenario × metric are computed from it on demand "
            "(`experiments.protocol.aggregate.read_result_set`, then `summarize_sets`).",
            "* `results.md`: the summary rows of the scenarios outside the robustness "
            "families as Markdown tables (the families' levels: the Robustness section).",
            "* `run.json`: the date and wall time of the run that wrote them.",
        ]
    else:
        md += [
            "* `results.json`: everything (config, provenance, scenarios with their env options "
            "and seeds, policies with their runs' metadata, one summary row per policy × "
            f"scenario × metric); schema `{SCHEMA}`, documented in "
            "`experiments/protocol/aggregate.py` and checked by "
            "`experiments/report/results.schema.json`.",
            "* `results.csv`: the summary rows (policy, kind, scenario, family, level, metric, "
            "unit, worse, n, n_valid, mean, ci_low, ci_high, cvar10, ratio, ratio_cvar10, "
            "seed_means, seed_ci_low, seed_ci_high, sources).",
            "* `episodes.csv`: one row per episode (policy, source, train_seed, scenario, "
            "episode, seed, steps, every metric).",
            "* `results.md`: every summary row as Markdown tables.",
        ]
    versions = record.provenance.get("versions") or {}
    md += ["", "Versions: " + ", ".join(f"{k} {v}" for k, v in versions.items() if v), ""]
    return md


def _robustness_section(
    comparison: Comparison, section: ReportSection, figures: Mapping[str, Path]
) -> list[str]:
    """Robustness scores per family and overall, passed ranges, and the robustness figures."""
    from experiments.protocol.robustness import LEVEL_PASSED, robustness_scores

    rows, specs, families, part = comparison.rows, comparison.specs, section.families, section.part
    scores = robustness_scores(rows, families, [s.label for s in specs])
    md = ["## Robustness", ""]
    md += [
        "One change at a time from the operator scenario (same episode seeds at every level), "
        "swept until policies break. Protocol v3: a level passes when at least "
        f"{LEVEL_PASSED:.0%} of its episodes are navigated (held: no fall, |θ2| < 1° after "
        "1 s; and the disk following the operator: RMS tracking ≤ 25°; a holding-only "
        "scenario counts held). Protocol v2 counted held only, so a policy upright while its "
        "disk ran 75-190° away from the target passed. Cells: the fraction of the family's "
        "levels passed, and the range of levels passed around the nominal one (the policy "
        "breaks beyond it; – : not even the nominal level). Overall: the mean over families.",
        "",
    ]
    header = ["policy", "overall"] + [f"{f.name} ({f.unit})" for f in families]
    lines = []
    for spec in specs:
        entry = scores.get(spec.label)
        if entry is None:
            continue
        line = [spec.label, f"{entry['overall']:.2f}"]
        for f in families:
            fam = entry["families"].get(f.name)
            if fam is None:
                line.append("")
                continue
            rng = fam["passed_range"]
            span = "–" if rng is None else f"[{rng[0]:g}, {rng[1]:g}]"
            line.append(f"{fam['score']:.2f} {span}")
        lines.append(line)
    md += [_md_table(header, lines), ""]
    if "breaking_points.png" in figures:
        md += ["![where each policy breaks](breaking_points.png)", ""]
    md += [
        "Robustness curves (mean and 95 % CI per level; outside the fell, held and navigated "
        "panels, a policy that fell in every episode of a family is left out of its panel; paired "
        "differences to hinf and lqr per level are in results.json):",
        "",
    ]
    for metric in part.robustness_metrics:
        name = part.robustness_file(metric)
        if name in figures:
            md += [f"![robustness {metric}]({name})", ""]
    paired, what = part.paired_file, f"{part.paired_metric} rate minus {part.baseline}'s"
    if paired is not None and paired in figures:
        md += [
            f"Paired per level: {what} on the same episodes, with the run-level bootstrap 95 % CI:",
            "",
            f"![{what}]({paired})",
            "",
        ]
    return md


def _swingup_robustness_section(
    comparison: Comparison, section: ReportSection, figures: Mapping[str, Path]
) -> list[str]:
    """The swing-up rate per level of each swing-up family, and its figures."""
    specs, families = comparison.specs, section.families
    cells = _cells(comparison.rows)
    md = ["## Swing-up robustness", ""]
    md += [
        "One change at a time from the swingup scenario (same episode seeds at every level). "
        "Cells: the fraction of episodes swung up (upright within 1° by 8 s, held to the end) "
        "per level.",
        "",
    ]
    for f in families:
        levels = [s for s in f.levels if any((p.label, s.name, "swung_up") in cells for p in specs)]
        header = ["policy"] + [f"{f.name} {s.label}" for s in levels]
        lines = []
        for spec in specs:
            found = [cells.get((spec.label, s.name, "swung_up")) for s in levels]
            if not any(found):
                continue
            lines.append([spec.label] + [_cell(r, ci=False) if r else "" for r in found])
        if lines:
            md += [f"**{f.description}**", "", _md_table(header, lines), ""]
    for metric in section.part.robustness_metrics:
        name = section.part.robustness_file(metric)
        if name in figures:
            md += [f"![swing-up robustness {metric}]({name})", ""]
    return md


def _swingup_leaderboard_section(
    board: Sequence[Mapping[str, Any]], names: Sequence[str]
) -> list[str]:
    """The swing-up leaderboard table and its rule."""
    from experiments.protocol.ranking import SWINGUP_RANKING_RULE

    rates = (
        ("swung-up rate", "not_swung_up_rate", True),
        ("fall rate (cable)", "fall_rate", False),
    )
    md = ["## Swing-up leaderboard", ""]
    md += _board_table(board, names, rates, SWINGUP_LEADERBOARD_COLUMNS)
    conditions = board[0]["conditions"] if board else 0
    md += [
        f"Columns: swung-up and fall rates over the {conditions} distinct swing-up conditions "
        "with 95 % intervals (Wilson, joined with the run-level bootstrap for learned "
        f"policies); then per scenario the mean, ×: the paired ratio to {SWINGUP_BASELINE}'s "
        "mean [run-level bootstrap 95 % CI], and (k/n) where only k of n episodes are valid "
        "(time to upright: the episodes upright at the end; work and disk angle: survivors). "
        "Only swing-up policies (the swingup baseline, agents trained on FurutaSwingUp-v0) "
        f"play these scenarios; the holding controllers never swing up. {SWINGUP_RANKING_RULE}",
        "",
    ]
    return md


def _board_table(
    board: Sequence[Mapping[str, Any]],
    names: Sequence[str],
    rates: Sequence[tuple[str, str, bool]],
    columns: Sequence[tuple[str, str]],
    extra: Sequence[tuple[str, str]] = (),
) -> list[str]:
    """A leaderboard as a Markdown table: rank, policy, the ranking's rates with their
    intervals (``(header, criterion, complement)``: ``complement`` shows 1 − the criterion,
    e.g. the navigated rate of ``not_navigated_rate``), the entries' ``extra`` values
    (``(header, key)``), the success rate per training seed and the worst seed's (agents
    of several seeds), P(better than next), then the evaluated (scenario, metric)
    ``columns``."""
    seeded = any(e.get("seed_success_rates") for e in board)
    header = ["rank", "policy", *(h for h, _, _ in rates), *(h for h, _ in extra)]
    header += ["success per seed (worst)"] if seeded else []
    header += ["P(better than next)"]
    present = [(s, m) for s, m in columns if s in names]
    header += [f"{s}: {_metric_label(m)} {_arrow(m)}" for s, m in present]
    lines = []
    for e in board:
        seeds = e["seeds"]
        policy = e["policy"] + (f" ({seeds} seed{'s' if seeds > 1 else ''})" if seeds else "")
        policy += " **new**" if e.get("new") else ""
        rank = f"={e['rank']}" if e["tied_with_above"] else str(e["rank"])
        line = [rank, policy]
        for _, criterion, complement in rates:
            c = dict(e["criteria"][criterion])
            if complement:
                c["value"] = 1.0 - c["value"]
                if c.get("ci_low") is not None:
                    c["ci_low"], c["ci_high"] = 1.0 - c["ci_high"], 1.0 - c["ci_low"]
            line.append(_interval_text(c))
        line += [format_value(e.get(key)) for _, key in extra]
        if seeded:
            line.append(_seeds_text(e.get("seed_success_rates")))
        p = e["p_better_than_next"]
        line.append("" if p is None else f"{p:.2f}")
        line += [_cell(e["columns"].get(c), ci=False, ratio=True) for c in present]
        lines.append(line)
    return [_md_table(header, lines), ""]


#: a seed is flagged when its success or tracking on a scenario is more than this many
#: times worse than its median sibling's (:func:`seed_flags`)
SEED_FLAG_RATIO = 1.5


def _success_metric(scenario: Scenario) -> str:
    """The per-episode success of a scenario: swung_up on the swing-up, else navigated."""
    return "swung_up" if scenario.task == "swingup" else "navigated"


def seed_flags(
    rows: Sequence[Mapping[str, Any]],
    specs: Sequence[PolicySpec],
    scenarios: Sequence[Scenario],
    ratio: float = SEED_FLAG_RATIO,
) -> list[dict[str, Any]]:
    """The seeds of an agent that are more than ``ratio`` × worse than their median sibling.

    For every agent with several training seeds and every scenario, each
    seed's mean (the summary rows' ``seed_means``) is compared with the
    median of its siblings' (the other seeds) in the metric's own worse
    direction: the success rate (navigated; swing-up: swung_up) is flagged
    when the median sibling's is more than ``ratio`` times the seed's (a seed
    with no success beside siblings with some: always), the RMS tracking
    error when the seed's is more than ``ratio`` times the median sibling's.

    Returns
    -------
    list of dict
        ``policy``, ``seed`` (the index in the policy's sources), ``source``,
        ``scenario``, ``metric``, ``value``, ``siblings`` (the median
        sibling's value) and ``times`` (how many times worse; inf when the
        seed has no success and its siblings some), in the order of
        ``specs`` × ``scenarios``.
    """
    cells = _cells(rows)
    flags: list[dict[str, Any]] = []
    for spec in specs:
        if spec.kind == "baseline" or len(spec.sources) < 2:
            continue
        for s in scenarios:
            for metric in (_success_metric(s), "rms_tracking"):
                r = cells.get((spec.label, s.name, metric))
                means = (r or {}).get("seed_means") or []
                if len(means) != len(spec.sources):
                    continue
                for i, value in enumerate(means):
                    others = [v for j, v in enumerate(means) if j != i and v is not None]
                    others = [v for v in others if math.isfinite(v)]
                    if value is None or not math.isfinite(value) or not others:
                        continue
                    median = float(np.median(others))
                    if metric == "rms_tracking":
                        worse = value > ratio * median
                        times = value / median if median else math.inf
                    else:
                        worse = median > ratio * value
                        times = median / value if value else math.inf
                    if worse:
                        flags.append(
                            {
                                "policy": spec.label,
                                "seed": i,
                                "source": str(spec.sources[i]),
                                "scenario": s.name,
                                "metric": metric,
                                "value": float(value),
                                "siblings": median,
                                "times": float(times),
                            }
                        )
    return flags


def _seeds_section(
    rows: Sequence[Mapping[str, Any]], specs: Sequence[PolicySpec], scenarios: Sequence[Scenario]
) -> list[str]:
    """The "Seeds" section: the flags of :func:`seed_flags` (nothing without a multi-seed
    agent)."""
    if not any(spec.kind != "baseline" and len(spec.sources) > 1 for spec in specs):
        return []
    flags = seed_flags(rows, specs, scenarios)
    md = ["## Seeds", ""]
    md += [
        "A recipe is only as good as its worst seed. An agent's seed is flagged when its "
        "success rate (navigated; swing-up: swung up) or its RMS tracking error on a scenario "
        f"is more than {SEED_FLAG_RATIO:g}× worse than the median of its sibling seeds'.",
        "",
    ]
    if not flags:
        return [*md, "No seed is flagged.", ""]
    header = ["policy", "seed (run)", "scenario", "metric", "seed", "median sibling", "× worse"]
    lines = [
        [
            f["policy"],
            f"{f['seed']} (`{Path(f['source']).name}`)",
            f["scenario"],
            f["metric"],
            format_value(f["value"]),
            format_value(f["siblings"]),
            "∞" if math.isinf(f["times"]) else f"{f['times']:.2f}",
        ]
        for f in flags
    ]
    return [*md, _md_table(header, lines), ""]


def _seeds_text(values: Sequence[float] | None) -> str:
    """Per-seed values and the worst (the smallest: a success rate), e.g. ``0.95 / 0.6
    (0.6)``; empty for a single source."""
    if not values or len(values) < 2:
        return ""
    return " / ".join(format_value(v, 2) for v in values) + f" ({format_value(min(values), 2)})"


def _interval_text(c: Mapping[str, Any]) -> str:
    text = format_value(c["value"])
    if c.get("ci_low") is not None:
        text += f" [{format_value(c['ci_low'])}, {format_value(c['ci_high'])}]"
    return text


def _leaderboard_section(board: Sequence[Mapping[str, Any]], names: Sequence[str]) -> list[str]:
    """The leaderboard table and its two sentences (columns, ranking rule)."""
    from experiments.protocol.ranking import RANKING_RULE

    rates = (("fall rate", "fall_rate", False), ("success rate", "not_navigated_rate", True))
    md = ["## Leaderboard", ""]
    md += _board_table(board, names, rates, LEADERBOARD_COLUMNS, (("held rate", "held_rate"),))
    conditions = board[0]["conditions"] if board else 0
    md += [
        f"Columns: fall and success rates over the {conditions} distinct conditions (each set "
        "of episodes once) with 95 % intervals (Wilson, joined with the run-level bootstrap "
        "for learned policies); success is *navigated* (protocol v3: held, and where there "
        "are commands the disk following them, RMS tracking ≤ 25° to the operator's target or "
        "agreement ≥ 0.8 on pulses; without commands the same as held); the held rate "
        "(protocol v2's success) beside it; an agent's success rate per training seed and "
        "(its worst seed's); then per scenario the mean, ×: the paired ratio to hinf's mean "
        "over the episodes both have valid [run-level bootstrap 95 % CI] (↓: lower is better, "
        "↑: higher), and (k/n): only k of n episodes are valid, e.g. survivors for tracking "
        f"and effort, which are undefined after a fall. {RANKING_RULE}",
        "",
    ]
    return md


#: each part's leaderboard section, by its task: (entries, scenario names) -> Markdown lines
_BOARD_SECTIONS: dict[Task, Callable[[Sequence[Mapping[str, Any]], Sequence[str]], list[str]]] = {
    HOLD: _leaderboard_section,
    SWINGUP: _swingup_leaderboard_section,
}
#: each part's robustness section, by its task
_ROBUSTNESS_SECTIONS: dict[
    Task, Callable[[Comparison, ReportSection, Mapping[str, Path]], list[str]]
] = {
    HOLD: _robustness_section,
    SWINGUP: _swingup_robustness_section,
}


def _arrow(metric: str) -> str:
    from experiments.protocol.stats import better_direction

    return "↓" if better_direction(metric) == "lower" else "↑"


def _episodes(rows: Sequence[Mapping[str, Any]], scenario: str) -> str:
    for r in rows:
        if r["scenario"] == scenario:
            return str(r["n"] // max(1, r["sources"]))
    return "?"


def certificate_section(
    records: Sequence[Mapping[str, Any]],
    rows: Sequence[Mapping[str, Any]],
    roa_figure: str | None = None,
) -> list[str]:
    """The report's "Linear certificate" section: one row per policy (``furuta certify``)
    beside the simulated delay robustness, and where the two agree and where they don't."""
    cells = _cells(rows)
    delay_levels = sorted(
        {(r["level"], r["scenario"]) for r in rows if r.get("family") == "delay"},
        key=lambda t: t[0],
    )
    md = ["## Linear certificate", ""]
    md += [
        "`furuta certify` on FurutaHold-v0's nominal loop: the plant linearized at upright and "
        "discretized exactly at 100 Hz, with the velocity filter, the measurement delay and "
        "each controller's own states; a learned policy enters as its Jacobian at the upright "
        "observation. Quantization, noise, saturation and parameter ranges are left out. "
        "The delay margin counts whole 10 ms steps of measurement delay that make the linear "
        "loop unstable; the ROA is the share of a grid of initial (θ2 ≤ 15°, θ̇2 ≤ 60°/s) "
        "from which the nonlinear env settles below 0.1° within 5 s.",
        "",
    ]
    header = ["policy", "stable", "spectral radius", "‖T_zω‖∞", "delay margin", "disk margin"]
    header += ["u* (N·m)", "ROA"]
    header += [f"sim {s}: fell / held" for _, s in delay_levels]
    lines, agree, disagree = [], [], []
    for rec in records:
        if "error" in rec:
            lines.append(
                [rec["label"], "–", "–", "–", "–", "–", "–", "–"] + ["–"] * len(delay_levels)
            )
            disagree.append(f"{rec['label']}: not certified ({rec['error']})")
            continue
        norm = "–" if rec["hinf_norm"] is None else f"{rec['hinf_norm']:.3g}"
        dm = rec["delay_margin_steps"]
        dms = rec["delay_margin_s"]
        dm_text = (
            "0" if dm == 0 else f"{dm} steps" + ("" if dms is None else f" ({1e3 * dms:.1f} ms)")
        )
        disk = "–" if rec["disk_margin"] is None else f"{rec['disk_margin']:.3f}"
        roa = rec.get("roa_fraction")
        line = [
            rec["label"],
            "yes" if rec["stable"] else "**no**",
            f"{rec['spectral_radius']:.4f}",
            norm,
            dm_text,
            disk,
            f"{rec['equilibrium_torque']:.2g}",
            "–" if roa is None else f"{roa:.2f}",
        ]
        radii = rec["spectral_radius_by_delay"]
        for level, scenario in delay_levels:
            fell = cells.get((rec["policy"], scenario, "fell"), {}).get("mean")
            held = cells.get((rec["policy"], scenario, "held"), {}).get("mean")
            text = "–" if fell is None else f"{fell:.2f}"
            text += "" if held is None else f" / {held:.2f}"
            line.append(text)
            steps = round(level / 10)
            if fell is None or steps >= len(radii):
                continue
            stable = radii[steps] < 1.0
            holds = held >= 0.5 if held is not None else fell < 0.5
            what = f"{rec['label']} at {level:g} ms"
            if stable and holds:
                agree.append(f"{what}: stable, and it holds")
            elif not stable and fell >= 0.5:
                agree.append(f"{what}: unstable, and it falls")
            elif not stable:
                disagree.append(
                    f"{what}: linearly **unstable** (ρ = {radii[steps]:.3f}) but it falls in only "
                    f'{100 * fell:.0f} % of episodes: the robustness table\'s "no fall" hides an '
                    "instability held in a limit cycle by the torque limit"
                )
            else:
                disagree.append(
                    f"{what}: linearly stable (ρ = {radii[steps]:.3f}) but held in only "
                    f"{100 * (held if held is not None else 1 - fell):.0f} % of episodes "
                    "(quantization, saturation or the nonlinearity beyond the linear region)"
                )
        lines.append(line)
    md += [_md_table(header, lines), ""]
    if agree:
        md += ["Where the certificate and the simulation agree: " + "; ".join(agree) + ".", ""]
    if disagree:
        md += ["Where they do not:", ""] + [f"* {d}" for d in disagree] + [""]
    if roa_figure:
        md += [f"![sampled regions of attraction]({roa_figure})", ""]
    return md


# ----------------------------------------------------------------- training: curves, ablation
#: what the learning curves plot by default (the training evaluations' tracking error)
CURVE_METRIC = "rms_tracking"
#: per training env: (metric, its name in the text, unit, the baselines drawn beside it);
#: FurutaHold-v0 has no target to track, the swing-up's holding controllers never swing up
CURVE_METRICS: dict[str, tuple[str, str, str, tuple[str, ...]]] = {
    "FurutaNav-v0": (CURVE_METRIC, "RMS tracking", "°", ("hinf", "lqr")),
    "FurutaHold-v0": ("steady_rms_theta2", "steady RMS θ2", "°", ("hinf", "lqr")),
    "FurutaSwingUp-v0": ("uptime", "the fraction of time upright", "", ("swingup",)),
}


def _run_metadata(run_dir: Path) -> dict[str, Any]:
    """metadata.json of a run (or of its ``best/`` while the run is still training)."""
    import json

    for path in (run_dir / "metadata.json", run_dir / "best" / "metadata.json"):
        if path.is_file():
            return json.loads(path.read_text(encoding="utf-8"))
    raise FileNotFoundError(f"{run_dir} has no metadata.json")


def _evaluations(run_dir: Path) -> list[dict[str, Any]]:
    """A run's periodic evaluations, each with ``wall_time_s`` (older runs: interpolated)."""
    import json

    try:
        evals = json.loads((run_dir / "evaluations.json").read_text(encoding="utf-8"))
        meta = _run_metadata(run_dir)
    except (OSError, ValueError):
        return []
    done = float(meta.get("timesteps_done") or 0) or 1.0
    wall = float(meta.get("wall_time_s") or 0.0)
    out = []
    for e in evals:
        e = dict(e)
        if e.get("wall_time_s") is None:  # recorded before evaluations carried it
            e["wall_time_s"] = wall * e["timesteps"] / done
            e["wall_interpolated"] = True
        out.append(e)
    return out


def curve_stats(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and Student-t 95 % interval over seeds (axis 0) of ``values`` (seeds, points)."""
    from scipy import stats

    values = np.asarray(values, dtype=float)
    n = np.sum(np.isfinite(values), axis=0)
    mean = np.nanmean(values, axis=0)
    sd = np.nanstd(values, axis=0, ddof=1) if values.shape[0] > 1 else np.zeros_like(mean)
    half = np.where(n > 1, stats.t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(n), 0.0)
    return mean, mean - half, mean + half


def baseline_curve_levels(
    run_dir: Path, baselines: Sequence[str] = ("hinf", "lqr"), metric: str = CURVE_METRIC
) -> dict[str, float]:
    """The baselines' mean ``metric`` on the very episodes of a run's training evaluations
    (its env id and options, its evaluation seeds and episode count)."""

    import gymnasium as gym

    from agents.evaluation import evaluate, summarize
    from experiments.run.policies import make_policy
    from furuta_gym.observation import OBSERVATION_OPTIONS

    meta = _run_metadata(Path(run_dir))
    config = meta.get("config") or {}
    kwargs = {k: v for k, v in (meta.get("env_kwargs") or {}).items()}
    kwargs = {k: v for k, v in kwargs.items() if k not in OBSERVATION_OPTIONS}
    env = gym.make(meta["env_id"], **kwargs)
    out = {}
    for name in baselines:
        episodes = evaluate(
            make_policy(name, env),
            meta["env_id"],
            kwargs,
            n_episodes=int(config.get("n_eval_episodes", 5)),
            seed=int(config.get("eval_seed", 10_000)),
        )
        out[name] = summarize(episodes)[metric]
    env.close()
    return out


def _shown_path(source: str | Path) -> str:
    """A run's path as the report shows it: no machine's absolute path where it can be
    avoided (the shipped agents: ``agents/pretrained/...``; :func:`agents.config.portable_path`)."""
    from agents.config import portable_path

    return str(portable_path(source))


def plot_learning_curves(
    agents: Mapping[str, Sequence[str | Path]],
    path: str | Path,
    *,
    metric: str = CURVE_METRIC,
    baselines: Mapping[str, float] | None = None,
) -> Path:
    """The training evaluations' ``metric`` against env steps and wall seconds.

    One line per agent (label -> its seeds' run directories): the mean over
    seeds with a Student-t 95 % band, on the evaluation points the seeds
    share; ``baselines`` (name -> value, e.g. from
    :func:`baseline_curve_levels`) as horizontal lines.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from experiments.report.plots import _num, save_figure
    from furuta_gym.metrics import METRICS

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    interpolated = False
    for label, dirs in agents.items():
        runs = [_evaluations(Path(d)) for d in dirs]
        runs = [r for r in runs if r]
        if not runs:
            continue
        steps = sorted(set.intersection(*[{e["timesteps"] for e in r} for r in runs]))
        if not steps:
            continue
        pick = [[next(e for e in r if e["timesteps"] == t) for t in steps] for r in runs]
        # (a metric without a value, written as null, e.g. after every episode fell: NaN)
        values = np.array([[_num(e.get(metric)) for e in r] for r in pick])
        walls = np.array([[float(e["wall_time_s"]) for e in r] for r in pick])
        interpolated |= any(e.get("wall_interpolated") for r in pick for e in r)
        mean, low, high = curve_stats(values)
        text = f"{label} ({len(runs)} seed{'s' if len(runs) > 1 else ''})"
        for ax, x in ((axes[0], np.array(steps, dtype=float)), (axes[1], walls.mean(axis=0))):
            (line,) = ax.plot(x, mean, marker="o", ms=3, label=text)
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2)
    for name, value in (baselines or {}).items():
        for ax in axes:
            ax.axhline(value, ls="--", lw=1, color="k" if name == BASELINE else "0.5")
        axes[1].annotate(name, (1.0, value), xycoords=("axes fraction", "data"), fontsize=8)
    unit = METRICS.get(metric, ("", ""))[0]
    axes[0].set_xlabel("environment steps")
    axes[1].set_xlabel("wall-clock seconds" + (" (some interpolated)" if interpolated else ""))
    axes[0].set_ylabel(f"{metric} ({unit})" if unit else metric)
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("training evaluations: mean and 95 % CI over seeds; baselines dashed")
    return save_figure(fig, path)


#: (metric, label) columns of the ablation table, per scenario
ABLATION_METRICS = (("fell", "falls"), ("rms_tracking", "tracking °"), ("rms_torque", "torque N·m"))


def ablation_table(
    rows: Sequence[Mapping[str, Any]],
    variants: Sequence[tuple[str, str]],
    scenarios: Sequence[str] = ("hold", "pulses", "operator", "montecarlo"),
) -> str:
    """A Markdown table of what each training choice gives.

    Parameters
    ----------
    rows
        :func:`experiments.protocol.aggregate.summarize_sets` rows.
    variants
        (policy label, what differs from the full recipe), in table order; the
        baselines can be listed too.
    scenarios
        Scenario columns; a scenario without a row for a variant leaves its cells empty.
    """
    cells = _cells(rows)
    header = ["agent", "what changes"]
    for scenario in scenarios:
        header += [f"{scenario}: {text}" for metric, text in ABLATION_METRICS]
    lines = []
    for label, what in variants:
        line = [label, what]
        for scenario in scenarios:
            for metric, _ in ABLATION_METRICS:
                line.append(_cell(cells.get((label, scenario, metric)), ci=True))
        lines.append(line)
    return _md_table(header, lines)


def training_section(specs: Sequence[PolicySpec], out_dir: str | Path) -> tuple[str, Path | None]:
    """The report's "Training" section and its figure ``learning_curves.png``.

    The agents whose runs recorded periodic evaluations and that trained on
    the same env and options as the first of them get a curve; ``hinf`` and
    ``lqr`` are measured on the same evaluation episodes. Returns the
    Markdown text ("" when no agent has evaluations) and the figure's path.
    """
    import json

    groups: dict[str, tuple[str, ...]] = {}
    setting = None
    for spec in specs:
        if spec.kind != "agent":
            continue
        dirs = tuple(d for d in spec.sources if (Path(d) / "evaluations.json").is_file())
        if not dirs:
            continue
        meta = _run_metadata(Path(dirs[0]))
        this = (meta.get("env_id"), json.dumps(meta.get("env_kwargs"), sort_keys=True))
        setting = setting or this
        if this == setting:
            groups[spec.label] = dirs
    if not groups:
        return "", None
    assert setting is not None  # (set with the first group)
    first = Path(next(iter(groups.values()))[0])
    metric, name, unit, baselines = CURVE_METRICS.get(
        str(setting[0]), CURVE_METRICS["FurutaNav-v0"]
    )
    levels = baseline_curve_levels(first, baselines, metric)
    path = plot_learning_curves(
        groups, Path(out_dir) / "learning_curves.png", metric=metric, baselines=levels
    )
    lines = [
        "",
        "## Training",
        "",
        f"Learning curves of {', '.join(groups)} on {setting[0]} with their training options "
        f"({name} of the periodic evaluations, mean and 95 % CI over seeds); "
        + ", ".join(f"{k} {format_value(v)}{unit}" for k, v in levels.items())
        + " on the same episodes.",
        "",
        "![learning curves](learning_curves.png)",
        "",
    ]
    return "\n".join(lines), path
