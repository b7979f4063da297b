import json

import pytest
from PIL import Image

from experiments.cli import main

SCENARIOS = ["--scenario", "hold", "--scenario", "pulses"]
SCENARIOS += ["--scenario", "m_w@-50%", "--scenario", "m_w@0%"]


def summary_rows(out):
    """The summary rows of a lean result set, computed from its episodes (results.json
    keeps none)."""
    from experiments.protocol.aggregate import read_result_set, summarize_sets
    from experiments.protocol.scenarios import get_scenario

    doc, sets, specs = read_result_set(out)
    return summarize_sets(sets, specs, [get_scenario(n) for n in doc["scenarios"]])


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    argv = ["compare", "--algos", "ppo", "--seeds", "1", "--timesteps", "256"]
    argv += ["--train-eval-freq", "0"]
    argv += ["--baselines", "hinf", "zero", *SCENARIOS, "--episodes", "2", "--no-progress"]
    argv += ["--scenario", "delay@10ms", "--roa-grid", "2"]
    argv += ["--runs-dir", str(root / "runs"), "--out", str(root / "report")]
    assert main(argv) == 0
    return root, argv


def test_compare_writes_the_report(compared, capsys):
    root, _ = compared
    report = root / "report"
    names = {p.name for p in report.iterdir()}
    expected = {"report.md", "results.json", "episodes.npz", "results.md", "run.json"}
    expected |= {"timeseries_pulses.png", "bars.png", "robustness_fell.png"}
    expected |= {"robustness_held.png", "robustness_steady_max_theta2.png"}
    expected |= {
        "robustness_navigated.png",
        "robustness_rms_tracking.png",
        "breaking_points.png",
        "robustness_navigated_vs_hinf.png",
    }
    expected |= {"episode_hinf.gif", "episode_zero.gif", "episode_ppo.gif"}
    expected |= {"roa.png", "certificates.json"}
    assert expected <= names
    for name in names:
        if name.endswith(".png"):
            assert (report / name).read_bytes()[:4] == b"\x89PNG", name
    gif = Image.open(report / "episode_hinf.gif")
    assert gif.n_frames == 101  # hold: 1000 steps, every 10th, and the first frame
    assert gif.size == (640, 400)
    # The same frames as MP4 videos, real time (10 fps), linked from report.md.
    import imageio_ffmpeg

    for name in ("hinf", "zero", "ppo"):
        assert (report / f"episode_{name}.mp4").is_file(), name
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(report / "episode_hinf.mp4"))
    assert frames == 101 and seconds == pytest.approx(10.1, abs=0.05)

    text = (report / "report.md").read_text()
    assert "## Leaderboard" in text and "| 1 | hinf |" in text
    assert "| rank | policy | fall rate | success rate | held rate |" in text  # protocol v3
    assert "## Seeds" not in text  # one seed: nothing to compare
    assert "same episode seeds" in text and "Wall time, date and git commit: in `run.json`" in text
    assert "Git commit:" not in text  # the lean report: the same bytes at any commit
    assert "K = [0.1202, 2.4531, 0.4280]" in text and "| ppo (1 seed) |" in text
    assert "![Pulse train (figs. 8-13 in simulation)](timeseries_pulses.png)" in text
    assert "[hinf](episode_hinf.mp4)" in text and "[ppo](episode_ppo.mp4)" in text
    # The linear certificate beside the simulated delay robustness (furuta certify).
    assert "## Linear certificate" in text and "![sampled regions of attraction](roa.png)" in text
    assert "hinf at 10 ms: unstable, and it falls" in text
    certs = json.loads((report / "certificates.json").read_text())["certificates"]
    by_label = {c["label"]: c for c in certs}
    assert by_label["hinf"]["stable"] is True and by_label["hinf"]["delay_margin_steps"] == 1
    assert by_label["zero"]["stable"] is False and by_label["zero"]["roa_fraction"] == 0.0
    doc = json.loads((report / "results.json").read_text())
    assert doc["config"]["design"]["gamma"] == pytest.approx(4.1608, abs=1e-3)
    assert [r["seed"] for r in doc["config"]["runs"]] == [0]
    assert doc["policies"]["ppo"]["kind"] == "agent"
    assert "summary" not in doc and "created" not in doc  # the lean set: no dates
    assert {r["scenario"] for r in summary_rows(report)} == {
        "hold",
        "pulses",
        "m_w@-50%",
        "m_w@0%",
        "delay@10ms",
    }
    run = json.loads((report / "run.json").read_text())
    assert run["wall_time_s"] > 0 and len(run["git_commit"]) == 40
    assert "git_commit" not in doc["provenance"] and doc["provenance"]["python"]
    assert not {"results.csv", "episodes.csv"} & names  # the lean set


def test_compare_reuses_matching_runs_and_refuses_to_replace_others(compared, capsys, monkeypatch):
    root, argv = compared
    assert not (root / "report" / ".shards").exists()  # gone once the report is written
    out = root / "again"
    argv = [*argv[:-1], str(out), "--no-gif"]
    # Killed after the evaluation: the finished shards stay, and the rerun plays none again.
    import experiments.report.writer

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(experiments.report.writer, "write_report", killed)
        assert main(argv) == 130
    shards = list((out / ".shards").glob("*.npz"))
    assert len(shards) == 12  # 3 policies × (hold, pulses, m_w levels, delay@10ms)
    capsys.readouterr()
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "12 of 12 shards kept by an interrupted run" in text
    assert not (out / ".shards").exists()
    assert text.count("reuse") == 1 and "trained" not in text
    assert not any(p.suffix in (".gif", ".mp4") for p in out.iterdir())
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
        (["--episodes", "1000000"], "--episodes: episodes must be at most 100000"),
        (["--roa-grid", "400"], "--roa-grid must be 0 or from 2 to 201, got 400"),
        (["--scenario", "windy"], "unknown scenario 'windy'"),
        (["--timesteps", "ppo=abc"], "--timesteps expects N or ALGO=N"),
        (["--baselines", "pid"], "unknown baseline 'pid'"),
        (["--train-env-kwargs", "speed=2"], "unknown Furuta env option"),
        (["--policy", "runs/missing"], "unknown policy 'runs/missing'"),
        (["--residual", "swingup"], "--residual swingup does not fit --train-env FurutaNav-v0"),
        (["--train-env", "FurutaSwingUp-v0", "--residual", "lqr"], "--residual lqr does not fit"),
        (["--residual", "swingup-v1"], "--residual swingup-v1 does not fit"),
        (["--train-env", "FurutaSwingUp-v0", "--residual", "lqg"], "--residual lqg does not fit"),
        (["--residual-only"], "--residual-only needs --residual BASE"),
        (["--quick", "--residual", "--residual-only"], "--residual-only needs --residual BASE"),
        (["--hyperparams", "td3=x.yml"], "--hyperparams 'td3=x.yml': 'td3' is not in --algos"),
        (["--hyperparams", "ppo="], "--hyperparams expects FILE or ALGO=FILE, got 'ppo='"),
        (["--hyperparams", "{tmp}/missing.yml"], "cannot read hyperparameter file"),
        (["--hyperparams", "ppo={tmp}/bad.yml"], "[FurutaNav-v0]: policy is missing"),
        (
            ["--train-env", "FurutaHold-v0", "--hyperparams", "ppo={quick}"],
            "ppo_residual_lqg_quick.yml has no entry for FurutaHold-v0",
        ),
    ],
)
def test_bad_arguments_exit_2(extra, message, capsys, tmp_path):
    from experiments.cli.compare import quick_recipe

    (tmp_path / "bad.yml").write_text("FurutaNav-v0:\n  n_timesteps: 512\n")
    extra = [
        a.replace("{tmp}", str(tmp_path)).replace("{quick}", quick_recipe("ppo")) for a in extra
    ]
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--out", str(tmp_path / "r"), "--runs-dir", str(tmp_path), *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_compare_pretrained_evaluates_the_shipped_agents_with_learning_curves(tmp_path, capsys):
    out = tmp_path / "report"
    argv = ["compare", "--pretrained", "--baselines", "hinf", "--scenario", "hold"]
    argv += ["--episodes", "1", "--no-gif", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert (
        "shipped pretrained agents: ppo-residual-lqg-track (5 seeds), ppo-residual-lqr (3 seeds), "
        "ppo-residual-swingup (3 seeds), ppo-residual-swingup3 (5 seeds)"
    ) in printed
    doc = json.loads((out / "results.json").read_text())
    assert doc["policies"]["ppo-residual-lqr"]["kind"] == "agent"
    assert len(doc["policies"]["ppo-residual-lqr"]["sources"]) == 3
    text = (out / "report.md").read_text()
    assert "## Training" in text and (out / "learning_curves.png").read_bytes()[:4] == b"\x89PNG"


def test_quick_renders_the_videos_of_hinf_and_the_best_agent_only(tmp_path):
    out = tmp_path / "quick"
    argv = ["compare", "--quick", "--algos", "--baselines", "zero", "--scenario", "hold"]
    argv += ["--episodes", "1", "--roa-grid", "0", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads((out / "results.json").read_text())
    board = [e["policy"] for e in doc["leaderboard"]["entries"] if e["kind"] == "agent"]
    videos = sorted(p.name for p in out.glob("episode_*.mp4"))
    assert videos == sorted({"episode_hinf.mp4", f"episode_{board[0]}.mp4"})
    assert sorted(p.name for p in out.glob("episode_*.gif")) == [
        v.replace(".mp4", ".gif") for v in videos
    ]


def test_compare_ranks_the_swing_up_task_by_its_own_rule(tmp_path, capsys):
    """A swing-up agent and the swingup baseline play the swing-up scenarios only, hinf the
    holding one; each task has its leaderboard, tables and figures."""
    from tests.experiments.cli.test_evaluate import validate_against_the_schema

    out = tmp_path / "report"
    argv = ["compare", "--algos", "ppo", "--train-env", "FurutaSwingUp-v0", "--seeds", "1"]
    argv += ["--timesteps", "256", "--train-eval-freq", "0", "--baselines", "hinf", "swingup"]
    argv += ["--scenario", "hold", "--scenario", "swingup", "--scenario", "swingup_torque@0.1Nm"]
    argv += ["--scenario", "swingup_torque@0.2Nm", "--episodes", "2", "--roa-grid", "2"]
    argv += ["--no-gif", "--no-progress", "--runs-dir", str(tmp_path / "runs"), "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "swing-up leaderboard" in printed and "1. swingup" in printed
    doc = json.loads((out / "results.json").read_text())
    validate_against_the_schema(doc)
    summary = summary_rows(out)
    played = {(r["policy"], r["scenario"]) for r in summary}
    assert ("hinf", "hold") in played and not any(p == "hinf" and s != "hold" for p, s in played)
    assert {s for p, s in played if p in ("ppo", "swingup")} == {
        "swingup",
        "swingup_torque@0.1Nm",
        "swingup_torque@0.2Nm",
    }
    assert [e["policy"] for e in doc["leaderboard"]["entries"]] == ["hinf"]
    swing = doc["swingup_leaderboard"]
    assert [e["policy"] for e in swing["entries"]] == ["swingup", "ppo"]  # 256 steps: no swing
    assert swing["conditions"] == ["swingup", "swingup_torque@0.1Nm"]  # 0.2 N·m is nominal
    assert swing["entries"][0]["swung_up_rate"] == pytest.approx(0.5)  # 0.1 N·m: none
    rows = {(r["policy"], r["scenario"], r["metric"]): r for r in summary}
    assert rows[("ppo", "swingup", "work")]["paired"].keys() == {"swingup"}
    text = (out / "report.md").read_text()
    assert "## Swing-up leaderboard" in text and "## Swing-up robustness" in text
    assert "| 1 | swingup |" in text and "the holding controllers never swing up" in text
    assert "### swingup\n" in text and "### swingup_torque@0.1Nm" not in text  # robustness
    for name in ("bars_swingup.png", "timeseries_swingup.png", "robustness_swingup_swung_up.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", name
    # The certificate is of the holding task's policies only.
    certs = json.loads((out / "certificates.json").read_text())["certificates"]
    assert [c["policy"] for c in certs] == ["hinf"]


def _make_run_paragraph():
    """The README's paragraph on `make run` (Getting started)."""
    from pathlib import Path

    text = (Path(__file__).parents[3] / "README.md").read_text(encoding="utf-8")
    start = text.index("`make run` compares")
    return text[start : text.index("\n\n", start)]


def test_the_quick_recipe_parses_and_its_budget_is_the_documented_one():
    """--quick's recipe: PPO's residual on lqg on FurutaNav-v0, a budget of whole updates, and
    the same budget in the recipe's header, furuta compare's help and the README."""
    import experiments.cli.compare as compare
    from agents.hyperparams import read_entry, resolve

    path = compare.quick_recipe("ppo")
    hp = resolve("ppo", compare.QUICK_TRAIN_ENV, path)
    assert hp.source.endswith("ppo_residual_lqg_quick.yml#FurutaNav-v0")
    n_steps, n_envs = hp.algo_kwargs["n_steps"], hp.n_envs
    assert (n_steps, n_envs) == (512, 8) and hp.n_timesteps == 24 * n_steps * n_envs == 98_304
    assert hp.env_kwargs["reward_weights"] == "tracking" and hp.env_kwargs["mask_theta1"]
    assert read_entry(path, "FurutaNav-v0")[0]["policy_kwargs"].endswith("log_std_init=-3.0)")
    budget = f"{hp.n_timesteps:,}"
    header = open(path, encoding="utf-8").read().split("\nFurutaNav-v0:")[0]
    assert f"{budget} steps (24 updates of 8 envs x 512 steps)" in header
    assert f"({budget} steps, 1 seed," in compare.__doc__
    paragraph = _make_run_paragraph()
    assert f"`lqg` on FurutaNav-v0 for {budget} steps" in " ".join(paragraph.split())
    assert compare.QUICK_RESIDUALS == ["lqg"] and compare.QUICK_ALGOS == ["ppo"]


def test_quick_trains_the_residual_on_lqg_with_its_recipe_and_reuses_it(tmp_path, capsys):
    """--quick trains ppo-residual-lqg-quick (and no plain PPO) with the quick recipe, prints
    what it changed against lqg, and a rerun reuses the run (the recipe is what it checks).
    On two workers the baselines and shipped agents are played while it trains: the same
    episodes as the rerun on one."""
    out, runs = tmp_path / "quick", tmp_path / "runs"
    argv = ["compare", "--quick", "--timesteps", "ppo=4096", "--baselines", "lqg"]
    argv += ["--scenario", "hold", "--scenario", "operator", "--episodes", "1"]
    argv += ["--roa-grid", "0", "--no-gif", "--no-progress", "--runs-dir", str(runs)]
    assert main([*argv, "--jobs", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "trained: ppo residual on lqg, seeds [0], on FurutaNav-v0" in printed
    assert [p.name for p in runs.iterdir()] == ["ppo-FurutaNav-v0-seed0-residual-lqg"]
    meta = json.loads((runs / "ppo-FurutaNav-v0-seed0-residual-lqg" / "metadata.json").read_text())
    assert meta["residual"] == "lqg" and meta["timesteps_done"] == 4096
    assert (
        meta["hyperparams_source"] == "agents/hyperparams/ppo_residual_lqg_quick.yml#FurutaNav-v0"
    )
    doc = json.loads((out / "results.json").read_text())
    assert "ppo-residual-lqg-quick" in doc["policies"] and "ppo-quick" not in doc["policies"]
    assert doc["config"]["hyperparams"] == {"ppo": "agents/hyperparams/ppo_residual_lqg_quick.yml"}
    assert doc["config"]["residual_only"] is True and doc["config"]["timesteps"] == {"ppo": 4096}
    line = next(x for x in printed.splitlines() if "against its base" in x)
    assert line.startswith("  ppo-residual-lqg-quick against its base lqg (where its training ")
    assert "fell 0.000 vs 0.000" in line and "operator RMS tracking" in line
    assert "kept by an interrupted run" not in printed  # the shards played alongside
    assert main([*argv, "--jobs", "1", "--out", str(tmp_path / "again")]) == 0
    assert "ppo-residual-lqg seed 0: reuse" in capsys.readouterr().out
    again = (tmp_path / "again" / "episodes.npz").read_bytes()
    assert (out / "episodes.npz").read_bytes() == again


def test_compare_hyperparams_gives_the_recipe_and_its_budget(tmp_path, capsys):
    """--hyperparams ALGO=FILE trains with FILE's entry and budget; --residual-only leaves the
    plain agent out."""
    recipe = tmp_path / "mine.yml"
    recipe.write_text(
        "FurutaHold-v0:\n  n_timesteps: 512\n  policy: MlpPolicy\n  n_envs: 2\n  n_steps: 128\n"
    )
    runs = tmp_path / "runs"
    argv = ["compare", "--algos", "ppo", "--seeds", "1", "--train-env", "FurutaHold-v0"]
    argv += ["--hyperparams", f"ppo={recipe}", "--residual", "lqr", "--residual-only"]
    argv += ["--baselines", "zero", "--scenario", "hold", "--episodes", "1", "--roa-grid", "0"]
    argv += ["--train-eval-freq", "0", "--no-gif", "--no-progress", "--runs-dir", str(runs)]
    assert main([*argv, "--out", str(tmp_path / "report")]) == 0
    assert [p.name for p in runs.iterdir()] == ["ppo-FurutaHold-v0-seed0-residual-lqr"]
    meta = json.loads((runs / "ppo-FurutaHold-v0-seed0-residual-lqr" / "metadata.json").read_text())
    assert meta["timesteps_done"] == 512 and meta["n_envs"] == 2
    assert meta["hyperparams_source"].endswith("mine.yml#FurutaHold-v0")
    # The plain agent joins without --residual-only (on by default only with --quick).
    argv[argv.index("--residual-only")] = "--no-residual-only"
    assert main([*argv, "--out", str(tmp_path / "both")]) == 0
    assert sorted(p.name for p in runs.iterdir()) == [
        "ppo-FurutaHold-v0-seed0",
        "ppo-FurutaHold-v0-seed0-residual-lqr",
    ]
    assert "ppo-residual-lqr seed 0: reuse" in capsys.readouterr().out
