import math
import re

import numpy as np
import pytest
from PIL import Image

from experiments.protocol.scenarios import FAMILIES
from experiments.report.plots import plot_metric_bars, plot_robustness, write_gif, write_mp4


def row(policy, scenario, metric, mean, low=None, high=None):
    return {
        "policy": policy,
        "scenario": scenario,
        "metric": metric,
        "mean": mean,
        "ci_low": mean if low is None else low,
        "ci_high": mean if high is None else high,
        "cvar10": mean,
        "ratio": None,
    }


def test_bars_and_robustness_figures(tmp_path):
    rows = []
    family = FAMILIES["delay"]
    for p, slope in (("hinf", 0.5), ("lqr", 0.0)):
        rows.append(row(p, "hold", "fell", 0.1, 0.0, 0.3))
        rows.append(row(p, "hold", "rms_tracking", math.nan))
        for s in family.levels:
            rows.append(row(p, s.name, "fell", min(1.0, slope * s.level / 10), 0.0, 1.0))
    bars = plot_metric_bars(rows, ["hold"], ["fell", "rms_tracking"], tmp_path / "b.png")
    curves = plot_robustness(rows, list(FAMILIES.values()), "fell", tmp_path / "r.png")
    for path in (bars, curves):
        assert path.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="no family"):
        plot_robustness(rows, [FAMILIES["m_w"]], "fell", tmp_path / "x.png")
    with pytest.raises(ValueError):
        plot_metric_bars(rows, [], ["fell"], tmp_path / "y.png")


def test_write_gif_round_trip_and_bad_frames(tmp_path):
    frames = [np.full((8, 12, 3), 40 * k, dtype=np.uint8) for k in range(5)]
    frames[4][:, :, 0] = 250  # a colour only the last frame has
    path = write_gif(frames, tmp_path / "a.gif", fps=10)
    gif = Image.open(path)
    assert gif.n_frames == 5 and gif.size == (12, 8) and gif.info["duration"] == 100
    gif.seek(3)
    assert np.asarray(gif.convert("RGB"))[0, 0].tolist() == pytest.approx([120] * 3, abs=8)
    gif.seek(4)
    assert np.asarray(gif.convert("RGB"))[0, 0].tolist() == pytest.approx([250, 160, 160], abs=8)
    with pytest.raises(ValueError, match="at least one frame"):
        write_gif([], tmp_path / "b.gif")
    with pytest.raises(ValueError, match="uint8"):
        write_gif([frames[0], np.zeros((8, 12, 3))], tmp_path / "c.gif")
    assert not (tmp_path / "c.gif").exists()


def test_write_mp4_round_trip_and_bad_frames(tmp_path):
    import imageio_ffmpeg

    frames = [np.full((9, 17, 3), 40 * k, dtype=np.uint8) for k in range(6)]
    path = write_mp4(frames, tmp_path / "a.mp4", fps=10)
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    assert meta["size"] == (16, 8) and meta["fps"] == 10  # odd sizes lose a row, a column
    decoded = [np.frombuffer(f, np.uint8).reshape(8, 16, 3) for f in reader]
    assert len(decoded) == 6
    assert [round(float(f.mean())) for f in decoded] == pytest.approx(
        [40 * k for k in range(6)], abs=4
    )
    with pytest.raises(ValueError, match="at least one frame"):
        write_mp4([], tmp_path / "b.mp4")
    with pytest.raises(ValueError, match="like the first"):
        write_mp4([frames[0], np.zeros((9, 17, 3))], tmp_path / "c.mp4")
    assert not (tmp_path / "c.mp4").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["a.mp4"]  # no temporary file left


def test_training_section_of_swing_up_agents_plots_their_uptime(tmp_path):
    """Swing-up runs: the curve is the fraction of time upright (they have no target to
    track), with the swingup baseline on the same evaluation episodes beside it."""
    from agents import train
    from agents.config import TrainConfig
    from experiments.report.writer import training_section
    from experiments.run.rollout import PolicySpec

    run = train(
        TrainConfig(
            algo="ppo",
            env_id="FurutaSwingUp-v0",
            timesteps=128,
            n_envs=2,
            overrides={"n_steps": 32, "batch_size": 32, "n_epochs": 1},
            out=tmp_path / "run",
            progress_bar=False,
            tensorboard=False,
            eval_freq=64,
            n_eval_episodes=1,
            checkpoint_freq=0,
        )
    )
    text, path = training_section([PolicySpec("ppo", "agent", (str(run),))], tmp_path)
    assert "the fraction of time upright of the periodic evaluations" in text
    assert "swingup " in text and "hinf" not in text
    assert path is not None and path.read_bytes()[:4] == b"\x89PNG"


def test_seed_flags_compare_each_seed_with_its_median_sibling():
    from experiments.protocol.scenarios import get_scenario
    from experiments.report.writer import _board_table, _seeds_section, seed_flags
    from experiments.run.rollout import PolicySpec

    op, swing = get_scenario("operator"), get_scenario("swingup")
    agent = PolicySpec("agent", "agent", ("runs/s0", "runs/s1", "runs/s2", "runs/s3"))
    base = PolicySpec("hinf", "baseline", ("hinf",))
    rows = [
        {**row("agent", "operator", "navigated", 0.8), "seed_means": [0.95, 0.9, 0.6, 1.0]},
        {**row("agent", "operator", "rms_tracking", 20), "seed_means": [17.0, 48.0, 18.0, 25.0]},
        {**row("agent", "swingup", "swung_up", 0.5), "seed_means": [0.0, 0.7, 0.6, 0.0]},
        {**row("hinf", "operator", "navigated", 0.2), "seed_means": None},
    ]
    flags = seed_flags(rows, [agent, base], [op, swing])
    got = {(f["scenario"], f["metric"], f["seed"]) for f in flags}
    # navigated: seed 2's 0.6 against the median 0.95 of 0.95, 0.9, 1.0 is 1.58× worse;
    # tracking: seed 1's 48° against the median 18° of 17, 18, 25 is 2.7× worse, seed 3's
    # 25° against 18° only 1.39×; swung up: seeds 0 and 3 never, their siblings' median > 0.
    assert got == {
        ("operator", "navigated", 2),
        ("operator", "rms_tracking", 1),
        ("swingup", "swung_up", 0),
        ("swingup", "swung_up", 3),
    }
    nav = next(f for f in flags if f["metric"] == "navigated")
    assert nav["siblings"] == pytest.approx(0.95) and nav["times"] == pytest.approx(0.95 / 0.6)
    assert nav["source"] == "runs/s2"
    assert math.isinf(next(f for f in flags if f["metric"] == "swung_up")["times"])
    text = "\n".join(_seeds_section(rows, [agent, base], [op, swing]))
    assert "## Seeds" in text and "| agent | 1 (`s1`) | operator | rms_tracking | 48 | 18 |" in text
    assert _seeds_section(rows, [base], [op]) == []  # no agent of several seeds
    # The leaderboard shows each seed's success rate and the worst seed's.
    criteria = {"value": 0.1, "ci_low": None, "ci_high": None}
    entry = {
        "rank": 1,
        "policy": "agent",
        "seeds": 4,
        "tied_with_above": False,
        "criteria": {"not_navigated_rate": criteria},
        "held_rate": 1.0,
        "seed_success_rates": [0.95, 0.9, 0.6, 1.0],
        "p_better_than_next": None,
        "columns": {},
    }
    rates = (("success rate", "not_navigated_rate", True),)
    table = _board_table([entry], ["operator"], rates, (), (("held rate", "held_rate"),))[0]
    assert "| success per seed (worst) |" in table
    assert "| 1 | agent (4 seeds) | 0.9 | 1 | 0.95 / 0.9 / 0.6 / 1 (0.6) |" in table


def test_report_text_has_each_part_in_turn_and_names_every_planned_figure_once():
    """A hinf and swingup comparison: the holding part's leaderboard and robustness before
    the swing-up part's, and every figure of the plan linked once, in its section."""
    from experiments.protocol.aggregate import summarize_sets
    from experiments.protocol.records import EpisodeSet, PolicySpec
    from experiments.protocol.scenarios import get_scenario
    from experiments.report.figures import Comparison, plan_figures, report_sections
    from experiments.report.writer import ReportRecord, _report_text, leaderboard
    from experiments.run.rollout import plays
    from furuta_gym.metrics import METRICS

    specs = [
        PolicySpec("hinf", "baseline", ("hinf",)),
        PolicySpec("swingup", "baseline", ("swingup",)),
    ]
    names = ["hold", "operator", "m_w@-50%", "m_w@0%", "swingup"]
    names += ["swingup_torque@0.1Nm", "swingup_torque@0.2Nm"]
    scenarios = [get_scenario(n) for n in names]
    rng = np.random.default_rng(0)
    sets = []
    for spec in specs:
        for s in (s for s in scenarios if plays(spec, s)):
            metrics = {m: rng.random(4) for m in METRICS}
            for m in ("fell", "held", "navigated", "swung_up"):
                metrics[m] = (rng.random(4) > 0.5).astype(float)
            n = np.arange(4)
            sets.append(EpisodeSet(s.name, spec.label, spec.label, None, n, s.seed + n, n, metrics))
    rows = summarize_sets(sets, specs, scenarios)
    boards = [
        leaderboard(rows, specs, sets=sets, scenarios=scenarios, task=t)
        for t in ("hold", "swingup")
    ]
    comparison = Comparison(tuple(sets), tuple(specs), tuple(scenarios), tuple(rows))
    sections = report_sections(comparison, boards)
    plan = plan_figures(comparison, sections)
    record = ReportRecord("furuta compare", {}, None, (), (), {"versions": {}}, True, ("swingup",))
    text = _report_text(
        comparison, sections, record, figures={t.file: None for t in plan}, wall=1.0
    )
    heads = [line for line in text.split("\n") if line.startswith("## ")]
    assert heads == [
        "## Fair comparison",
        "## Leaderboard",
        "## Swing-up leaderboard",
        "## Policies",
        "## Main scenarios",
        "## Robustness",
        "## Swing-up robustness",
        "## Figures",
        "## Files",
    ]
    links = [name for line in text.split("\n") for name in re.findall(r"\]\(([^)]+)\)", line)]
    drawn = [t.file for t in plan]
    assert sorted(links) == sorted(drawn) and len(set(links)) == len(links)
    robust = text[text.index("## Robustness") : text.index("## Swing-up robustness")]
    assert "(robustness_navigated_vs_hinf.png)" in robust and "swingup_" not in robust
    assert "| 1 | swingup **new** |" in text and "| 1 | hinf |" in text  # marked new
    assert "### swingup\n" in text and "### swingup_torque@0.1Nm" not in text  # levels apart
