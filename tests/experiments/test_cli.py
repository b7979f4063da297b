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
    pyproject = (Path(__file__).parents[2] / "pyproject.toml").read_text()
    assert re.search(r'^version = "([^"]+)"', pyproject, re.M).group(1) == furuta_gym.__version__
    changelog = (Path(__file__).parents[2] / "CHANGELOG.md").read_text()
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

    root = Path(__file__).parents[2]
    package_data = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]
    for package in ("furuta_gym", "baselines", "agents", "experiments", "benchmarks"):
        assert (root / package / "py.typed").is_file(), package
        assert "py.typed" in package_data.get(package, []), package
