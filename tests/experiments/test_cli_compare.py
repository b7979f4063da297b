import json

import pytest
from PIL import Image

from experiments.cli import main

SCENARIOS = ["--scenario", "hold", "--scenario", "pulses"]
SCENARIOS += ["--scenario", "m_w@-50%", "--scenario", "m_w@0%"]


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    argv = ["compare", "--algos", "ppo", "--seeds", "1", "--timesteps", "256"]
    argv += ["--train-eval-freq", "0"]
    argv += ["--baselines", "hinf", "zero", *SCENARIOS, "--episodes", "2", "--no-progress"]
    argv += ["--runs-dir", str(root / "runs"), "--out", str(root / "report")]
    assert main(argv) == 0
    return root, argv


def test_compare_writes_the_report(compared, capsys):
    root, _ = compared
    report = root / "report"
    names = {p.name for p in report.iterdir()}
    expected = {"report.md", "results.json", "results.csv", "episodes.csv", "results.md"}
    expected |= {"timeseries_pulses.png", "bars.png", "robustness_fell.png"}
    expected |= {"robustness_held.png", "robustness_steady_max_theta2.png"}
    expected |= {"robustness_rms_tracking.png", "breaking_points.png"}
    expected |= {"episode_hinf.gif", "episode_zero.gif", "episode_ppo.gif"}
    assert expected <= names
    for name in names:
        if name.endswith(".png"):
            assert (report / name).read_bytes()[:4] == b"\x89PNG", name
    gif = Image.open(report / "episode_hinf.gif")
    assert gif.n_frames == 101  # hold: 1000 steps, every 10th, and the first frame
    assert gif.size == (640, 400)

    text = (report / "report.md").read_text()
    assert "## Leaderboard" in text and "| 1 | hinf |" in text
    assert "same episode seeds" in text and "Wall time:" in text and "Git commit:" in text
    assert "K = [0.1202, 2.4531, 0.4280]" in text and "| ppo (1 seed) |" in text
    assert "![Pulse train (figs. 8-13 in simulation)](timeseries_pulses.png)" in text
    doc = json.loads((report / "results.json").read_text())
    assert doc["config"]["design"]["gamma"] == pytest.approx(4.1608, abs=1e-3)
    assert [r["seed"] for r in doc["config"]["runs"]] == [0]
    assert doc["policies"]["ppo"]["kind"] == "agent"
    assert {r["scenario"] for r in doc["summary"]} == {"hold", "pulses", "m_w@-50%", "m_w@0%"}
    assert doc["wall_time_s"] > 0


def test_compare_reuses_matching_runs_and_refuses_to_replace_others(compared, capsys):
    root, argv = compared
    out = root / "again"
    argv = [*argv[:-1], str(out), "--no-gif"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert text.count("reuse") == 1 and "trained" not in text
    assert not any(p.suffix == ".gif" for p in out.iterdir())
    changed = [a if a != "256" else "512" for a in argv]
    with pytest.raises(SystemExit) as exc:
        main(changed)
    assert exc.value.code == 2
    assert "holds a run of another set-up (timesteps is 256, wanted 512)" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--algos", "dqn"], "unknown algorithm 'dqn'"),
        (["--seeds", "0"], "--seeds must be at least 1"),
        (["--episodes", "0"], "--episodes must be at least 1"),
        (["--scenario", "windy"], "unknown scenario 'windy'"),
        (["--timesteps", "ppo=abc"], "--timesteps expects N or ALGO=N"),
        (["--baselines", "pid"], "unknown baseline 'pid'"),
        (["--train-env-kwargs", "speed=2"], "unknown Furuta env option"),
        (["--policy", "runs/missing"], "unknown policy 'runs/missing'"),
    ],
)
def test_bad_arguments_exit_2(extra, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--out", str(tmp_path / "r"), "--runs-dir", str(tmp_path), *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
