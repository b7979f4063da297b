"""The report's figure plan: which figures a hold-only, a swing-up-only and a mixed
comparison draw, to which files, of which policies and episodes (experiments.report.figures)."""

import json
import typing

import numpy as np
import pytest

from experiments.protocol.records import EpisodeSet, PolicySpec
from experiments.protocol.scenarios import FAMILIES, SWINGUP_FAMILIES, get_scenario
from experiments.report.figures import (
    RENDERERS,
    BarsFigure,
    BreakingPointsFigure,
    Comparison,
    EpisodeVideo,
    FigureTask,
    RobustnessFigure,
    TraceFigure,
    draw,
    plan_figures,
    report_sections,
)
from furuta_gym.metrics import METRICS

HOLD_SCENARIOS = ["hold", "pulses", "operator", "m_w@-50%", "m_w@0%"]
SWING_SCENARIOS = ["swingup", "swingup-montecarlo", "swingup_torque@0.1Nm", "swingup_torque@0.2Nm"]
HOLD_ROBUSTNESS = [
    "robustness_fell.png",
    "robustness_held.png",
    "robustness_navigated.png",
    "robustness_steady_max_theta2.png",
    "robustness_rms_tracking.png",
]
SWING_ROBUSTNESS = ["robustness_swingup_swung_up.png", "robustness_swingup_time_to_upright.png"]


def run_dir(tmp_path, name, env_id):
    """A run directory whose metadata says what it trained on (all policy_task reads)."""
    path = tmp_path / name
    path.mkdir()
    (path / "metadata.json").write_text(json.dumps({"env_id": env_id}))
    return str(path)


def episodes(spec, source, scenario, fell=0.0):
    """Two episodes of ``source`` in ``scenario``, every metric 0 but ``fell``."""
    metrics = {m: np.zeros(2) for m in METRICS}
    metrics["fell"] = np.full(2, fell)
    n = np.arange(2)
    return EpisodeSet(scenario, spec.label, source, None, n, n + 1, np.full(2, 100), metrics)


def comparison(specs, names, falls=None):
    """Every spec plays the scenarios of its task among ``names`` (``falls``: the fall rate of
    a source on every scenario, default 0); one summary row per policy × scenario."""
    from experiments.run.rollout import plays

    scenarios = [get_scenario(n) for n in names]
    falls = falls or {}
    sets = [
        episodes(spec, src, s.name, falls.get(src, 0.0))
        for spec in specs
        for s in scenarios
        if plays(spec, s)
        for src in spec.sources
    ]
    rows = [
        {"policy": x.policy, "scenario": x.scenario, "metric": "fell"}
        for x in sets
        if x.source == next(s for s in specs if s.label == x.policy).sources[0]
    ]
    return Comparison(tuple(sets), tuple(specs), tuple(scenarios), tuple(rows))


def board(*entries):
    """Leaderboard entries, in rank order: (policy, kind)."""
    return [{"policy": p, "kind": k} for p, k in entries]


def files(plan):
    return [t.file for t in plan]


@pytest.fixture
def hold_agent(tmp_path):
    """An agent of three seeds on FurutaNav-v0; seed 2 is its median (falls 0, 1, 0.5)."""
    dirs = tuple(run_dir(tmp_path, f"ppo-seed{k}", "FurutaNav-v0") for k in range(3))
    return PolicySpec("ppo", "agent", dirs)


@pytest.fixture
def swing_agent(tmp_path):
    return PolicySpec("ppo-swing", "agent", (run_dir(tmp_path, "swing", "FurutaSwingUp-v0"),))


def test_hold_only_comparison_plans_the_paper_figures_robustness_and_every_video(hold_agent):
    hinf, lqr = PolicySpec("hinf", "baseline", ("hinf",)), PolicySpec("lqr", "baseline", ("lqr",))
    s0, s1, s2 = hold_agent.sources
    comp = comparison([hinf, lqr, hold_agent], HOLD_SCENARIOS, {s0: 0.0, s1: 1.0, s2: 0.5})
    boards = (board(("ppo", "agent"), ("hinf", "baseline"), ("lqr", "baseline")), [])
    hold, swing = report_sections(comp, boards)
    assert hold.best == hold_agent and hold.best_source == s2  # the median seed, not the best
    assert [f.name for f in hold.families] == ["m_w"] and hold.video_scenario.name == "operator"
    assert swing.best is None and swing.families == () and not swing.has_scenarios

    plan = plan_figures(comp, (hold, swing))
    videos = ["episode_hinf.gif", "episode_lqr.gif", "episode_ppo.gif"]
    assert files(plan) == [
        "timeseries_pulses.png",
        "timeseries_operator.png",
        "bars.png",
        *HOLD_ROBUSTNESS,
        "breaking_points.png",
        "robustness_navigated_vs_hinf.png",
        *videos,
    ]
    pulses = plan[0]
    assert isinstance(pulses, TraceFigure) and pulses.estimates  # the observer's ŵ1, ŵ3
    assert pulses.policies == (("hinf", "hinf"), ("ppo (ppo-seed2)", s2))
    assert pulses.title == "pulses, episode 0 (seed 200000): figs. 8-13 in simulation"
    bars = plan[2]
    assert isinstance(bars, BarsFigure) and bars.scenarios == ("hold", "pulses", "operator")
    assert bars.metrics[:3] == ("fell", "held", "navigated")
    paired = plan[-4]
    assert isinstance(paired, RobustnessFigure) and paired.paired == "hinf"
    assert paired.metric == "navigated" and paired.families == (FAMILIES["m_w"],)
    breaking = plan[-5]
    assert isinstance(breaking, BreakingPointsFigure)
    assert breaking.policies == ("hinf", "lqr", "ppo")
    video = plan[-1]
    assert isinstance(video, EpisodeVideo) and video.source == 2 and video.mp4 == "episode_ppo.mp4"
    assert {t.scenario.name for t in plan[-3:]} == {"operator"}

    # Whose videos: hinf's and the best agent's (--quick), the marked ones', none.
    key = plan_figures(comp, (hold, swing), videos="key")
    assert files(key)[-2:] == ["episode_hinf.gif", "episode_ppo.gif"]
    marked = plan_figures(comp, (hold, swing), videos="marked", marked=["lqr"])
    assert [t.file for t in marked if isinstance(t, EpisodeVideo)] == ["episode_lqr.gif"]
    assert files(plan_figures(comp, (hold, swing), gifs=False)) == files(plan)[:-3]
    with pytest.raises(ValueError, match="'all', 'key' or 'marked'"):
        plan_figures(comp, (hold, swing), gifs=False, videos="some")


def test_without_hinf_or_a_second_level_the_hold_plan_drops_those_figures():
    lqr = PolicySpec("lqr", "baseline", ("lqr",))
    comp = comparison([lqr], ["hold", "m_w@0%"])
    sections = report_sections(comp, (board(("lqr", "baseline")), []))
    # no pulses/operator traces, no family of two levels, no agent: bars and the video only
    assert files(plan_figures(comp, sections)) == ["bars.png", "episode_lqr.gif"]
    comp = comparison([lqr], ["operator", "m_w@-50%", "m_w@0%"])
    sections = report_sections(comp, (board(("lqr", "baseline")), []))
    plan = plan_figures(comp, sections, gifs=False)
    # neither hinf nor an agent: no time series; no paired figure against hinf
    assert files(plan) == ["bars.png", *HOLD_ROBUSTNESS, "breaking_points.png"]


def test_swing_up_only_comparison_plans_its_own_files(swing_agent):
    swingup = PolicySpec("swingup", "baseline", ("swingup",))
    comp = comparison([swingup, swing_agent], SWING_SCENARIOS)
    boards = ([], board(("swingup", "baseline"), ("ppo-swing", "agent")))
    hold, swing = report_sections(comp, boards)
    assert not hold.has_scenarios and hold.best is None
    assert swing.best == swing_agent and swing.video_scenario.name == "swingup"
    assert swing.families == (SWINGUP_FAMILIES["swingup_torque"],)

    plan = plan_figures(comp, (hold, swing))
    assert files(plan) == [
        "timeseries_swingup.png",
        "bars_swingup.png",
        *SWING_ROBUSTNESS,
        "episode_swingup.gif",
        "episode_ppo-swing.gif",
    ]
    trace = plan[0]
    assert not trace.estimates and trace.title == "swingup, episode 0 (seed 500000)"
    assert trace.policies == (("swingup", "swingup"), ("ppo-swing (swing)", swing_agent.sources[0]))
    assert plan[1].scenarios == ("swingup", "swingup-montecarlo")
    assert plan[1].metrics[0] == "swung_up"
    assert {t.scenario.name for t in plan[-2:]} == {"swingup"}


def test_mixed_comparison_plans_each_kind_for_both_tasks_in_turn(hold_agent, swing_agent):
    hinf, swingup = (
        PolicySpec("hinf", "baseline", ("hinf",)),
        PolicySpec("swingup", "baseline", ("swingup",)),
    )
    custom = PolicySpec("mine", "custom", ("mine",))
    specs = [hinf, swingup, hold_agent, swing_agent, custom]
    comp = comparison(specs, ["operator", "m_w@-50%", "m_w@0%", *SWING_SCENARIOS])
    boards = (
        board(("hinf", "baseline"), ("ppo", "agent"), ("mine", "custom")),
        board(("ppo-swing", "agent"), ("swingup", "baseline")),
    )
    sections = report_sections(comp, boards)
    plan = plan_figures(comp, sections)
    assert files(plan) == [
        "timeseries_operator.png",
        "timeseries_swingup.png",
        "bars.png",
        "bars_swingup.png",
        *HOLD_ROBUSTNESS,
        "breaking_points.png",
        "robustness_navigated_vs_hinf.png",
        *SWING_ROBUSTNESS,
        "episode_hinf.gif",
        "episode_swingup.gif",
        "episode_ppo.gif",
        "episode_ppo-swing.gif",
        "episode_mine.gif",
    ]
    shown = {t.spec.label: t.scenario.name for t in plan if isinstance(t, EpisodeVideo)}
    # each policy's video is of its own task's scenario; a custom policy's of the holding one
    assert shown == {
        "hinf": "operator",
        "swingup": "swingup",
        "ppo": "operator",
        "ppo-swing": "swingup",
        "mine": "operator",
    }
    # each part's robustness figures are of its own families
    robust = [t for t in plan if isinstance(t, RobustnessFigure)]
    assert [[f.name for f in t.families] for t in robust] == [["m_w"]] * 6 + [
        ["swingup_torque"]
    ] * 2
    key = plan_figures(comp, sections, videos="key")
    assert [t.file for t in key if isinstance(t, EpisodeVideo)] == [
        "episode_hinf.gif",
        "episode_ppo.gif",
        "episode_ppo-swing.gif",
    ]


def test_figures_text_names_each_part_best_agent_and_video_scenario(hold_agent, swing_agent):
    from experiments.report.writer import _figures_text

    hinf, swingup = (
        PolicySpec("hinf", "baseline", ("hinf",)),
        PolicySpec("swingup", "baseline", ("swingup",)),
    )
    comp = comparison([hinf, swingup, hold_agent, swing_agent], ["operator", "swingup"])
    boards = (board(("ppo", "agent"), ("hinf", "baseline")), board(("ppo-swing", "agent")))
    sections = report_sections(comp, boards)
    figures = {n: None for n in ("bars_swingup.png", "timeseries_operator.png", "bars.png")}
    figures |= {"episode_hinf.gif": None, "episode_hinf.mp4": None}
    text = "\n".join(_figures_text(sections, figures))
    assert "Best agent (the first agent of the leaderboard): `ppo`, shown with its median" in text
    assert "Best swing-up agent (the first agent of the swing-up leaderboard): `ppo-swing`" in text
    assert "(by the swing-up score on swingup)" in text
    # the captions in the plan's order (time series, then bars), whatever the files' order
    order = [
        text.index(f"]({n})") for n in ("timeseries_operator.png", "bars.png", "bars_swingup.png")
    ]
    assert order == sorted(order)
    assert "Episode 0 of `operator` per policy; the swing-up policies: of `swingup`" in text
    assert "MP4 videos (H.264, real time): [hinf](episode_hinf.mp4)." in text


def test_every_kind_has_a_renderer_and_a_figure_without_data_writes_nothing(tmp_path):
    assert set(RENDERERS) == set(typing.get_args(FigureTask))
    lqr = PolicySpec("lqr", "baseline", ("lqr",))
    comp = comparison([lqr], ["pulses"])  # no trace kept
    trace = TraceFigure("timeseries_pulses.png", "pulses", (("lqr", "lqr"),), "t", True)
    assert draw(trace, comp, tmp_path) == {}
    assert not any(tmp_path.iterdir())
