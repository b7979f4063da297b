"""The report's figures, planned as typed tasks and drawn by one renderer per kind.

A comparison has up to two parts, one per leaderboard (:class:`TaskPart`): the
holding and navigation task (:data:`HOLD_PART`: hinf beside the best agent, the
paper's figs. 8-13 in simulation, the robustness families, where each policy
breaks) and the swing-up task (:data:`SWINGUP_PART`). Both are drawn by the same
code, parametrized by their part:

* :func:`report_sections`: per part, a :class:`ReportSection` of the comparison
  (its leaderboard, its families evaluated at two levels or more, its best agent
  shown at its median training seed, the scenario of its videos);
* :func:`plan_figures`: the list of figures to draw, one frozen dataclass per
  figure (:class:`TraceFigure`, :class:`BarsFigure`, :class:`RobustnessFigure`,
  :class:`BreakingPointsFigure`, :class:`EpisodeVideo`): what to draw, from which
  rows or episodes, to which file;
* :data:`RENDERERS`: each kind's renderer (the task type -> a function drawing it
  with :mod:`experiments.report.plots`); :func:`draw` draws one task.

Also here: the episode videos' frames (:func:`render_episode`, :func:`render_gif`)
and the agents' median training seed (:func:`median_source`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from experiments.protocol.aggregate import BASELINE, SWINGUP_BASELINE
from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.protocol.scenarios import FAMILIES, SWINGUP_FAMILIES, Family, Scenario
from experiments.run.rollout import PolicySource, policy_task, scenario_task
from furuta_gym.tasks import HOLD, SWINGUP, Task

__all__ = [
    "HOLD_PART",
    "MAIN_METRICS",
    "PARTS",
    "RENDERERS",
    "ROBUSTNESS_METRICS",
    "SWINGUP_MAIN_METRICS",
    "SWINGUP_PART",
    "SWINGUP_ROBUSTNESS_METRICS",
    "TRACE_SCENARIOS",
    "VIDEO_POLICIES",
    "BarsFigure",
    "BreakingPointsFigure",
    "Comparison",
    "EpisodeVideo",
    "FigureTask",
    "ReportSection",
    "RobustnessFigure",
    "TaskPart",
    "TraceFigure",
    "draw",
    "family_rows",
    "median_source",
    "part_of",
    "plan_figures",
    "render_episode",
    "render_gif",
    "report_sections",
    "slug",
]

#: metrics of the bar chart and the per-scenario tables
MAIN_METRICS = (
    "fell",
    "held",
    "navigated",
    "steady_max_theta2",
    "rms_tracking",
    "agreement",
    "rms_torque",
)
#: metrics with a robustness figure
ROBUSTNESS_METRICS = ("fell", "held", "navigated", "steady_max_theta2", "rms_tracking")
#: metrics of the swing-up bar chart and the swing-up scenarios' tables
SWINGUP_MAIN_METRICS = ("swung_up", "fell", "time_to_upright", "max_theta1", "work", "rms_torque")
#: metrics with a swing-up robustness figure
SWINGUP_ROBUSTNESS_METRICS = ("swung_up", "time_to_upright")
#: whose videos the report renders: every policy's, hinf's and the best agents' (``key``,
#: ``furuta compare --quick``) or the ``marked`` ones' (``furuta leaderboard --add``)
VIDEO_POLICIES = ("all", "key", "marked")


@dataclass(frozen=True)
class TaskPart:
    """What the report shows of one task (one leaderboard): its figures and their files.

    Attributes
    ----------
    task : {"hold", "swingup"}
        The leaderboard's task (``"hold"``: the holding and navigation scenarios).
    baseline : str
        The baseline drawn beside the best agent in the time series.
    traces : tuple of (str, str)
        (scenario, caption) of the time series of episode 0, ``timeseries_<scenario>.png``.
    paper_traces : bool
        The time series are the paper's figs. 8-13 in simulation, with the
        disturbance observer's ŵ1, ŵ3 (its eq. (17) assumes the pendulum upright).
    bar_scenarios : tuple of str
        The scenarios of the bar chart, when evaluated.
    main_metrics : tuple of str
        The metrics of the bar chart and of the task's per-scenario tables.
    bars_file, bars_caption : str
    families : tuple of Family
        The task's robustness families (those evaluated at two levels or more are drawn).
    robustness_metrics : tuple of str
        Metrics with a robustness figure, ``<robustness_prefix><metric>.png``.
    robustness_prefix : str
    breaking_points : bool
        Draw ``breaking_points.png`` (:func:`experiments.protocol.robustness.robustness_scores`).
    paired_metric : str or None
        A paired robustness figure of this metric minus ``baseline``'s
        (``robustness_<metric>_vs_<baseline>.png``), when ``baseline`` is compared.
    video_scenario : str
        The scenario of the task's policies' videos, when evaluated.
    adjective : str
        How the text names the task's leaderboard and agents ("", "swing-up ").
    median_note : str
        How the text says which seed of the best agent the figures show.
    """

    task: Task
    baseline: str
    traces: tuple[tuple[str, str], ...]
    paper_traces: bool
    bar_scenarios: tuple[str, ...]
    main_metrics: tuple[str, ...]
    bars_file: str
    bars_caption: str
    families: tuple[Family, ...]
    robustness_metrics: tuple[str, ...]
    robustness_prefix: str
    breaking_points: bool
    paired_metric: str | None
    video_scenario: str
    adjective: str
    median_note: str

    def covers(self, scenario: Scenario) -> bool:
        """Whether ``scenario`` is of this task (:func:`experiments.run.rollout.scenario_task`)."""
        return scenario_task(scenario) == self.task

    def robustness_file(self, metric: str) -> str:
        """The file of ``metric``'s robustness figure."""
        return f"{self.robustness_prefix}{metric}.png"

    @property
    def paired_file(self) -> str | None:
        """The file of the paired robustness figure (None: the part has none)."""
        if self.paired_metric is None:
            return None
        return f"robustness_{self.paired_metric}_vs_{self.baseline}.png"


HOLD_PART = TaskPart(
    task=HOLD,
    baseline=BASELINE,
    traces=(
        ("pulses", "Pulse train (figs. 8-13 in simulation)"),
        ("operator", "Operator scenario"),
    ),
    paper_traces=True,
    bar_scenarios=("hold", "pulses", "operator", "montecarlo"),
    main_metrics=MAIN_METRICS,
    bars_file="bars.png",
    bars_caption="Main metrics: mean, 95 % CI, CVaR 10 % (a policy that fell in every episode "
    "of a scenario is shown in its fell panel only)",
    families=tuple(FAMILIES.values()),
    robustness_metrics=ROBUSTNESS_METRICS,
    robustness_prefix="robustness_",
    breaking_points=True,
    paired_metric="navigated",
    video_scenario="operator",
    adjective="",
    median_note="the middle of its seeds by the protocol score on operator, not the best seed",
)
SWINGUP_PART = TaskPart(
    task=SWINGUP,
    baseline=SWINGUP_BASELINE,
    traces=(("swingup", "Swing-up from hanging (θ2 = 180°: down, 0° and 360°: up)"),),
    paper_traces=False,
    bar_scenarios=("swingup", "swingup-montecarlo"),
    main_metrics=SWINGUP_MAIN_METRICS,
    bars_file="bars_swingup.png",
    bars_caption="Swing-up metrics: mean, 95 % CI, CVaR 10 %",
    families=tuple(SWINGUP_FAMILIES.values()),
    robustness_metrics=SWINGUP_ROBUSTNESS_METRICS,
    robustness_prefix="robustness_swingup_",
    breaking_points=False,
    paired_metric=None,
    video_scenario="swingup",
    adjective="swing-up ",
    median_note="by the swing-up score on swingup",
)
#: the parts of a report, in its order (the holding leaderboard first)
PARTS = (HOLD_PART, SWINGUP_PART)
#: the scenarios whose episode 0 the time-series figures draw (the only traces kept)
TRACE_SCENARIOS = tuple(name for part in PARTS for name, _ in part.traces)


def part_of(task: Task | None) -> TaskPart:
    """The part of a policy's or a scenario's task (a custom policy, None: holding)."""
    return SWINGUP_PART if task == SWINGUP else HOLD_PART


@dataclass(frozen=True)
class Comparison:
    """What a report is of: the episodes, the policies, the scenarios and the summary rows.

    Attributes
    ----------
    sets : tuple of EpisodeSet
        Episode 0's traces kept in :data:`TRACE_SCENARIOS`.
    specs : tuple of PolicySpec
    scenarios : tuple of Scenario
    rows : tuple of mapping
        :func:`experiments.protocol.aggregate.summarize_sets` of ``sets``.
    """

    sets: tuple[EpisodeSet, ...]
    specs: tuple[PolicySpec, ...]
    scenarios: tuple[Scenario, ...]
    rows: tuple[Mapping[str, Any], ...]

    @property
    def evaluated(self) -> set[str]:
        """The scenarios some policy played (those with summary rows)."""
        return {r["scenario"] for r in self.rows}

    @property
    def labels(self) -> list[str]:
        """The policies' labels, in order."""
        return [s.label for s in self.specs]

    def spec(self, label: str) -> PolicySpec | None:
        """The policy labelled ``label`` (None: not compared)."""
        return next((s for s in self.specs if s.label == label), None)


@dataclass(frozen=True)
class ReportSection:
    """One part of a comparison's report: what its text and its figures need.

    Attributes
    ----------
    part : TaskPart
    board : tuple of dict
        Its :func:`experiments.report.writer.leaderboard` entries (empty: none of its
        scenarios evaluated).
    families : tuple of Family
        Its families evaluated at two levels or more.
    best : PolicySpec or None
        The first agent of its leaderboard.
    best_source : str or None
        That agent's median training seed's source (:func:`median_source`).
    video_scenario : Scenario
        The scenario of its policies' videos (its preferred one, else its first
        scenario, else the comparison's first).
    has_scenarios : bool
        Whether the comparison has scenarios of this task at all.
    """

    part: TaskPart
    board: tuple[dict[str, Any], ...]
    families: tuple[Family, ...]
    best: PolicySpec | None
    best_source: str | None
    video_scenario: Scenario
    has_scenarios: bool


def report_sections(
    comparison: Comparison, boards: Sequence[Sequence[dict[str, Any]]]
) -> tuple[ReportSection, ...]:
    """The comparison's :class:`ReportSection` of each part of :data:`PARTS`.

    ``boards`` are the parts' leaderboard entries, in the order of :data:`PARTS`.
    """
    evaluated = comparison.evaluated
    by_name = {s.name: s for s in comparison.scenarios}
    sections = []
    for part, board in zip(PARTS, boards, strict=True):
        agents = [e for e in board if e["kind"] == "agent"]
        best = comparison.spec(agents[0]["policy"]) if agents else None
        own = [s for s in comparison.scenarios if part.covers(s)]
        sections.append(
            ReportSection(
                part=part,
                board=tuple(board),
                families=tuple(
                    f for f in part.families if sum(s.name in evaluated for s in f.levels) >= 2
                ),
                best=best,
                best_source=median_source(comparison.sets, best) if best is not None else None,
                video_scenario=by_name.get(part.video_scenario)
                or (own or list(comparison.scenarios))[0],
                has_scenarios=bool(own),
            )
        )
    return tuple(sections)


# ---------------------------------------------------------------------------- figure tasks
@dataclass(frozen=True)
class TraceFigure:
    """The time series of episode 0 of one scenario (:func:`~experiments.report.plots.plot_trace`).

    ``policies``: (legend label, source) overlaid, the baseline first; ``estimates``:
    with the disturbance observer's ŵ1, ŵ3 where the episode recorded them.
    """

    file: str
    scenario: str
    policies: tuple[tuple[str, str], ...]
    title: str
    estimates: bool


@dataclass(frozen=True)
class BarsFigure:
    """Each policy's mean, 95 % CI and CVaR 10 % per (metric, scenario)
    (:func:`~experiments.report.plots.plot_metric_bars`)."""

    file: str
    scenarios: tuple[str, ...]
    metrics: tuple[str, ...]


@dataclass(frozen=True)
class RobustnessFigure:
    """A metric against each family's level (:func:`~experiments.report.plots.plot_robustness`);
    with ``paired``, each policy's paired difference to that baseline."""

    file: str
    families: tuple[Family, ...]
    metric: str
    paired: str | None = None


@dataclass(frozen=True)
class BreakingPointsFigure:
    """Where each of ``policies`` breaks, per family and level
    (:func:`~experiments.report.plots.plot_breaking_points`)."""

    file: str
    families: tuple[Family, ...]
    policies: tuple[str, ...]


@dataclass(frozen=True)
class EpisodeVideo:
    """Episode 0 of ``scenario`` played by source ``source`` of ``spec``, as a GIF at
    ``file`` and an MP4 beside it (:func:`render_gif`)."""

    file: str
    spec: PolicySpec
    source: int
    scenario: Scenario

    @property
    def mp4(self) -> str:
        """The MP4's file name (the GIF's, ``.mp4``)."""
        return str(Path(self.file).with_suffix(".mp4"))


FigureTask = TraceFigure | BarsFigure | RobustnessFigure | BreakingPointsFigure | EpisodeVideo


def plan_figures(
    comparison: Comparison,
    sections: Sequence[ReportSection],
    *,
    gifs: bool = True,
    videos: str = "all",
    marked: Sequence[str] = (),
) -> list[FigureTask]:
    """The figures of a comparison's report, in the order they are drawn.

    Per kind, each section's: the time series of its trace scenarios (its baseline
    and its best agent, where evaluated), its bar chart, its robustness figures (with
    the breaking points and the paired figure of the holding part), then with ``gifs``
    one video per played policy (``videos``: whose, :data:`VIDEO_POLICIES`), of its
    task's section's video scenario. A figure whose data the comparison lacks is not
    planned. ``sections``: :func:`report_sections`, one per part of :data:`PARTS`.
    """
    if videos not in VIDEO_POLICIES:
        raise ValueError(f"video_policies must be 'all', 'key' or 'marked', got {videos!r}")
    evaluated = comparison.evaluated
    by_name = {s.name: s for s in comparison.scenarios}
    labels = comparison.labels
    tasks: list[FigureTask] = []
    for section in sections:
        part = section.part
        shown: list[tuple[PolicySpec | None, str | None]] = [
            (comparison.spec(part.baseline), part.baseline),
            (section.best, section.best_source),
        ]
        policies = tuple(
            (spec.label if spec.kind == "baseline" else f"{spec.label} ({Path(src).name})", src)
            for spec, src in shown
            if spec is not None and src is not None
        )
        for name, _ in part.traces:
            if name in evaluated and policies:
                title = f"{name}, episode 0 (seed {by_name[name].seed})"
                title += ": figs. 8-13 in simulation" if part.paper_traces else ""
                tasks.append(
                    TraceFigure(f"timeseries_{name}.png", name, policies, title, part.paper_traces)
                )
    for section in sections:
        part = section.part
        bars = tuple(s for s in part.bar_scenarios if s in evaluated)
        if bars:
            tasks.append(BarsFigure(part.bars_file, bars, part.main_metrics))
    for section in sections:
        part, families = section.part, section.families
        if not families:
            continue
        for metric in part.robustness_metrics:
            tasks.append(RobustnessFigure(part.robustness_file(metric), families, metric))
        if part.breaking_points:
            tasks.append(BreakingPointsFigure("breaking_points.png", families, tuple(labels)))
        if part.paired_file is not None and part.paired_metric and part.baseline in labels:
            tasks.append(
                RobustnessFigure(part.paired_file, families, part.paired_metric, part.baseline)
            )
    if not gifs:
        return tasks
    key = {BASELINE} | {s.best.label for s in sections if s.best is not None}
    if videos == "marked":
        key = set(marked)
    played = {s.policy for s in comparison.sets}
    by_task = {s.part.task: s for s in sections}
    for spec in comparison.specs:
        if spec.label in played and (videos == "all" or spec.label in key):
            index = (
                spec.sources.index(median_source(comparison.sets, spec))
                if spec.kind == "agent"
                else 0
            )
            scenario = by_task[part_of(policy_task(spec)).task].video_scenario
            tasks.append(EpisodeVideo(f"episode_{slug(spec.label)}.gif", spec, index, scenario))
    return tasks


# ------------------------------------------------------------------------------ renderers
#: a kind's renderer: (its task, the comparison, the file to write) -> the files written
Renderer = Callable[[Any, Comparison, Path], dict[str, Path]]


def _draw_trace(task: TraceFigure, comparison: Comparison, target: Path) -> dict[str, Path]:
    """The time series of the policies whose episode 0 of the scenario kept its traces."""
    from experiments.report.plots import plot_trace

    traces, estimates = {}, {}
    for label, source in task.policies:
        s = next(
            (
                x
                for x in comparison.sets
                if x.source == source and x.scenario == task.scenario and 0 in x.traces
            ),
            None,
        )
        if s is None:
            continue
        traces[label] = s.traces[0]
        if task.estimates and 0 in s.estimates:
            estimates[label] = s.estimates[0][:, [0, 2]]
    if not traces:
        return {}
    return {task.file: plot_trace(traces, target, title=task.title, estimates=estimates)}


def _draw_bars(task: BarsFigure, comparison: Comparison, target: Path) -> dict[str, Path]:
    """The bar chart of the task's scenarios and metrics."""
    from experiments.report.plots import plot_metric_bars

    return {task.file: plot_metric_bars(comparison.rows, task.scenarios, task.metrics, target)}


def _draw_robustness(
    task: RobustnessFigure, comparison: Comparison, target: Path
) -> dict[str, Path]:
    """The robustness curves of the task's families (paired: against its baseline)."""
    from experiments.report.plots import plot_robustness

    rows = family_rows(comparison.rows, task.families)
    return {task.file: plot_robustness(rows, task.families, task.metric, target, task.paired)}


def _draw_breaking_points(
    task: BreakingPointsFigure, comparison: Comparison, target: Path
) -> dict[str, Path]:
    """The breaking points of the task's policies over its families."""
    from experiments.protocol.robustness import robustness_scores
    from experiments.report.plots import plot_breaking_points

    scores = robustness_scores(comparison.rows, task.families, list(task.policies))
    return {task.file: plot_breaking_points(scores, task.families, target)}


def _draw_video(task: EpisodeVideo, comparison: Comparison, target: Path) -> dict[str, Path]:
    """The episode as a GIF and the same frames as an MP4 beside it."""
    del comparison  # the episode is played again, from its seed
    video = target.with_suffix(".mp4")
    gif = render_gif(PolicySource(task.spec, task.source), task.scenario, target, mp4=video)
    return {task.file: gif, video.name: video}


#: each kind of figure task -> its renderer
RENDERERS: dict[type, Renderer] = {
    TraceFigure: _draw_trace,
    BarsFigure: _draw_bars,
    RobustnessFigure: _draw_robustness,
    BreakingPointsFigure: _draw_breaking_points,
    EpisodeVideo: _draw_video,
}


def draw(task: FigureTask, comparison: Comparison, out_dir: str | Path) -> dict[str, Path]:
    """Draw one figure task into ``out_dir``; returns the files written by name (none when
    the comparison holds none of its data, e.g. no trace kept)."""
    return RENDERERS[type(task)](task, comparison, Path(out_dir) / task.file)


def family_rows(
    rows: Sequence[Mapping[str, Any]], families: Sequence[Family]
) -> list[Mapping[str, Any]]:
    """The summary rows of the families' levels (the policies that played them)."""
    levels = {s.name for f in families for s in f.levels}
    return [r for r in rows if r["scenario"] in levels]


def slug(label: str) -> str:
    """A policy label as a file name's part (other characters than -, _ and alphanumerics: _)."""
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in label)


# ------------------------------------------------------------------- videos, median seeds
def median_source(sets: Sequence[EpisodeSet], spec: PolicySpec) -> str:
    """The median training seed's source of ``spec`` on ``operator`` (a swing-up policy:
    ``swingup``; else its first scenario).

    The sources are sorted by :func:`furuta_gym.metrics.protocol_score` of
    their episodes (the swing-up score on a swing-up scenario), and the
    middle one (the lower middle for an even count) is returned: the figures
    show a typical seed, not the best one.
    """
    from furuta_gym.metrics import protocol_score

    own = [s for s in sets if s.policy == spec.label]
    if not own:
        raise ValueError(f"policy {spec.label!r} was not evaluated")
    played = {s.scenario for s in own}
    scenario = next((n for n in ("operator", "swingup") if n in played), own[0].scenario)
    chosen = [s for s in own if s.scenario == scenario]
    task = SWINGUP if policy_task(spec) == SWINGUP else HOLD

    def score(s: EpisodeSet) -> tuple[float, ...]:
        episodes = [{m: float(s.metrics[m][j]) for m in s.metrics} for j in range(len(s.episode))]
        return protocol_score(episodes, task)

    ordered = sorted(chosen, key=score)
    return ordered[(len(ordered) - 1) // 2].source


def render_episode(
    source: PolicySource,
    scenario: Scenario,
    *,
    episode: int = 0,
    every: int = 10,
    scale: float = 1.0,
) -> list[np.ndarray]:
    """The frames of episode ``episode`` of ``scenario`` played by one policy source.

    The env is ``gymnasium.make(scenario.env_id, render_mode="rgb_array", **options)``
    reset with the episode's seed, so it is the evaluated episode. The first frame
    and every ``every``-th step are kept (at 100 Hz, ``every=10`` is 10 frames per
    simulated second), scaled by ``scale``.
    """
    import gymnasium as gym
    from PIL import Image

    import furuta_gym  # noqa: F401

    options, idx = next((o, i) for o, i in scenario.episode_groups(episode + 1) if episode in i)
    del idx
    env = gym.make(scenario.env_id, render_mode="rgb_array", **options)
    policy = source.for_env(env)
    obs, _ = env.reset(seed=int(scenario.seed + episode))
    policy.reset()
    frames = []

    def grab() -> None:
        frame = np.asarray(env.render())  # (the rgb_array frame itself: no copy)
        if scale != 1.0:
            h, w = frame.shape[:2]
            size = (max(1, round(w * scale)), max(1, round(h * scale)))
            frame = np.asarray(Image.fromarray(frame).resize(size, Image.Resampling.BILINEAR))
        frames.append(frame)

    grab()
    k = 0
    while True:
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action)
        k += 1
        if k % every == 0 or terminated or truncated:
            grab()
        if terminated or truncated:
            break
    env.close()
    return frames


def render_gif(
    source: PolicySource,
    scenario: Scenario,
    path: str | Path,
    *,
    episode: int = 0,
    every: int = 10,
    scale: float = 1.0,
    fps: float = 10.0,
    mp4: str | Path | None = None,
) -> Path:
    """Render episode ``episode`` of ``scenario`` with one policy source as a GIF
    (see :func:`render_episode`), and the same frames as an MP4 at ``mp4`` if given.

    10 fps at ``every=10`` is real time at 100 Hz; full size compresses best
    (about 3 MB of GIF for 20 s).
    """
    from experiments.report.plots import write_gif, write_mp4

    frames = render_episode(source, scenario, episode=episode, every=every, scale=scale)
    if mp4 is not None:
        write_mp4(frames, mp4, fps=fps)
    return write_gif(frames, path, fps=fps)
