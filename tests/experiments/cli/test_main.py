import pytest

from experiments.cli import COMMANDS, main


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help_of_every_command(command, capsys):
    argv = ["--help"] if command is None else [command, "--help"]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: furuta")
    if command is None:
        assert all(name in out for name in COMMANDS)


def test_no_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    assert "COMMAND" in capsys.readouterr().err


def test_version_is_the_packages(capsys):
    import re
    from pathlib import Path

    import furuta_gym

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"furuta-gym {furuta_gym.__version__}"
    pyproject = (Path(__file__).parents[3] / "pyproject.toml").read_text()
    assert re.search(r'^version = "([^"]+)"', pyproject, re.M).group(1) == furuta_gym.__version__
    changelog = (Path(__file__).parents[3] / "CHANGELOG.md").read_text()
    assert f"## [{furuta_gym.__version__}]" in changelog


@pytest.mark.parametrize("command", list(COMMANDS))
def test_help_texts_are_plain_text_for_users(command, capsys):
    """No reStructuredText markup nor references to the project's issue tracker."""
    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    assert "``" not in out and ":func:" not in out and ":mod:" not in out
    assert "issue " not in out.lower()


def test_every_package_is_marked_typed():
    tomllib = pytest.importorskip("tomllib")
    from pathlib import Path

    root = Path(__file__).parents[3]
    package_data = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]
    for package in ("furuta_gym", "baselines", "agents", "experiments", "benchmarks"):
        assert (root / package / "py.typed").is_file(), package
        assert "py.typed" in package_data.get(package, []), package


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["rollout", "--seed", "-1"], "must be >= 0"),
        (["reproduce", "--seed", "-1"], "must be >= 0"),
    ],
)
def test_negative_seeds_are_usage_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as code:
        main(argv)
    assert code.value.code == 2 and message in capsys.readouterr().err


def test_an_out_that_is_a_file_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    for out in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        argv = ["evaluate", "--policy", "zero", "--scenario", "hold", "--episodes", "1"]
        with pytest.raises(SystemExit) as code:
            main([*argv, "--out", str(out), "--no-progress"])
        assert code.value.code == 2
        err = capsys.readouterr().err
        assert "is a file, not a directory" in err and "Traceback" not in err


def test_a_full_disk_is_one_line_and_loses_nothing(tmp_path, capsys, monkeypatch):
    import errno

    import furuta_gym.runinfo

    out = tmp_path / "eval"
    argv = ["evaluate", "--policy", "zero", "--scenario", "hold", "--episodes", "1"]
    argv += ["--out", str(out), "--no-progress"]
    assert main(argv) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(furuta_gym.runinfo.os, "fsync", full)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "No space left on device" in err and len(err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no .tmp, no half file


def test_a_stale_committed_design_is_one_line(capsys, monkeypatch):
    import baselines.designs as designs

    table = dict(designs.committed_table())
    K = table[("lqr", 0.01)]["K"]
    table[("lqr", 0.01)] = {"K": K * (1 + 1e-3)}  # as if the design had changed since
    monkeypatch.setattr(designs, "committed_table", lambda: table)
    assert main(["certify", "--policy", "lqr"]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "furuta certify: error: design 'lqr'" in err
    assert "python -m baselines.designs --write" in err
