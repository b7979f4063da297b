"""furuta leaderboard: the committed boards, and --add ranks a policy as a full compare would."""

import json

import pytest

from experiments.cli import main

AGENT = "agents/pretrained/ppo-residual-lqr-seed1"
#: a small scenario set: a holding scenario and two levels of a family
SMALL = ["--scenario", "hold", "--scenario", "m_w@-50%", "--scenario", "m_w@0%"]
SMALL += ["--episodes", "2"]
COMPARE = ["compare", "--algos", "--baselines", "hinf", "lqr", "zero", *SMALL]
COMPARE += ["--roa-grid", "0", "--no-gif", "--no-progress"]


@pytest.fixture(scope="module")
def boards(tmp_path_factory):
    """A committed result set of three baselines, the same compare with the agent added,
    and ``furuta leaderboard --add`` of that agent to the committed set."""
    from agents.config import PROJECT_ROOT

    root = tmp_path_factory.mktemp("leaderboard")
    assert main([*COMPARE, "--out", str(root / "committed")]) == 0
    full = [*COMPARE, "--policy", f"newcomer={PROJECT_ROOT / AGENT}", "--out", str(root / "full")]
    assert main(full) == 0
    argv = ["leaderboard", "--results", str(root / "committed"), "--no-progress"]
    argv += ["--add", f"newcomer={PROJECT_ROOT / AGENT}", "--out", str(root / "added")]
    return root, argv


def _entries(path):
    doc = json.loads((path / "results.json").read_text())
    return doc["leaderboard"]["entries"]


def test_add_gives_the_board_of_a_full_compare(boards, capsys):
    root, argv = boards
    capsys.readouterr()
    assert main(argv) == 0
    printed = capsys.readouterr().out
    added, full = root / "added", root / "full"
    # the same ranking code and paired bootstrap on the same episodes: the same board
    assert _entries(added) == _entries(full)
    assert [e["policy"] for e in _entries(full)][-1] == "zero"
    assert "newcomer" in [e["policy"] for e in _entries(full)]
    # the committed episodes read back are the played ones, and the new ones are as compare's
    assert (added / "episodes.npz").read_bytes() == (full / "episodes.npz").read_bytes()
    assert "<- new" in printed and printed.count("<- new") == 1
    line = next(x for x in printed.splitlines() if "<- new" in x)
    assert "newcomer" in line
    text = (added / "report.md").read_text()
    assert "newcomer (1 seed) **new**" in text and "## Robustness" in text
    assert (added / "robustness_navigated.png").read_bytes()[:4] == b"\x89PNG"
    assert (added / "episode_newcomer.mp4").is_file()
    assert not (added / "episode_hinf.mp4").exists()  # videos of the new entries only
    assert not (added / ".shards").exists()
    # the report's own result set ranks the same when printed
    assert main(["leaderboard", "--results", str(added)]) == 0
    again = capsys.readouterr().out
    assert "newcomer" in again and "<- new" not in again


def test_without_add_it_prints_the_committed_board(boards, capsys):
    root, _ = boards
    assert main(["leaderboard", "--results", str(root / "committed")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "3 policies, 3 scenarios" in lines[0]
    ranked = [x.split()[1] for x in lines if x.strip()[:2] in ("1.", "2.", "3.")]
    assert ranked == [e["policy"] for e in _entries(root / "committed")]


def test_the_committed_board_of_the_project_prints(capsys):
    """docs/report holds the committed lean result set."""
    assert main(["leaderboard"]) == 0
    out = capsys.readouterr().out
    assert "leaderboard (protocol v3" in out and "swing-up leaderboard" in out
    assert "ppo-residual-lqr" in out and "hinf" in out


@pytest.mark.parametrize(
    ("results", "add", "message"),
    [
        ("committed", "newcomer=runs/no-such-run", "unknown policy 'runs/no-such-run'"),
        ("committed", "hinf", "--add hinf: a committed entry is called 'hinf'"),
        ("full", f"newcomer={AGENT}", "--add newcomer: a committed entry is called 'newcomer'"),
    ],
)
def test_bad_runs_and_name_clashes_exit_2(boards, results, add, message, capsys):
    root, _ = boards
    out = root / f"bad-{len(add)}"
    with pytest.raises(SystemExit) as exc:
        main(["leaderboard", "--results", str(root / results), "--add", add, "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_other_conditions_exit_1_and_say_what_differs(boards, tmp_path, capsys):
    import shutil

    root, _ = boards
    moved = tmp_path / "committed"
    shutil.copytree(root / "committed", moved)
    doc = json.loads((moved / "results.json").read_text())
    doc["scenarios"]["hold"]["seed"] += 1
    doc["scenarios"]["m_w@0%"]["episodes_run"] = 5
    doc["scoring"]["version"] = "0.0.1"
    (moved / "results.json").write_text(json.dumps(doc))
    argv = ["leaderboard", "--results", str(moved), "--add", f"newcomer={AGENT}"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "scored by furuta-gym 0.0.1" in err
    assert "scenario hold: seed" in err and "scenario m_w@0%: 5 episodes committed, 2 here" in err
    assert "furuta compare" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_an_interrupt_leaves_no_board_and_the_rerun_reuses_the_shards(
    boards, tmp_path, capsys, monkeypatch
):
    import experiments.report.writer

    root, argv = boards
    out = tmp_path / "added"
    argv = [*argv[:-1], str(out), "--no-gif"]

    def killed(*args, **kwargs):
        raise KeyboardInterrupt

    out.mkdir()
    for stale in ("report.md", "results.json"):  # a board of an earlier run there
        (out / stale).write_text("an earlier board")
    with monkeypatch.context() as m:
        m.setattr(experiments.report.writer, "write_report", killed)
        assert main(argv) == 130
    # no board at all rather than one that does not go with the files beside it
    assert not (out / "report.md").exists() and not (out / "results.json").exists()
    kept = list((out / ".shards").glob("*.npz"))
    assert len(kept) == 2  # hold, and the m_w levels in lockstep
    capsys.readouterr()
    assert main(argv) == 0
    assert "2 of 2 shards kept by an interrupted run" in capsys.readouterr().out
    assert _entries(out) == _entries(root / "full")
