"""The README's Python examples run as written."""

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        exec(compile(block, str(README), "exec"), {"__name__": "readme"})


PACKAGES = ("furuta_gym", "baselines", "agents", "experiments", "benchmarks")


def _layout(readme: Path) -> dict[str, set[str]]:
    """The names the Layout block of ``readme`` gives under each package's folder."""
    block = re.search(
        r"^## Layout\n\n```\n(.*?)```", readme.read_text(encoding="utf-8"), re.S | re.M
    )
    assert block, "the README has no Layout block"
    names: dict[str, set[str]] = {}
    current = None
    for line in block.group(1).splitlines():
        head = re.match(r"^(\w+)/\s", line)
        if head:
            current = head.group(1)
        if current is not None:
            names.setdefault(current, set()).update(re.findall(r"[A-Za-z_][\w<>]*", line))
    return names


def missing_modules(readme: Path, root: Path) -> list[str]:
    """The modules of the packages under ``root`` that the Layout of ``readme`` does not name."""
    layout = _layout(readme)
    missing = []
    for package in PACKAGES:
        listed = layout.get(package, set())
        for path in sorted((root / package).glob("*.py")):
            name = path.stem
            if name == "__init__":
                continue
            if name.startswith("cli_") and name != "cli_common" and "cli_<command>" in listed:
                continue  # "one cli_<command>.py per subcommand"
            if name not in listed:
                missing.append(f"{package}/{path.name}")
    return missing


def test_readme_layout_lists_every_module():
    assert missing_modules(README, README.parent) == []


def test_the_layout_check_reports_a_module_left_out(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(
        "## Layout\n\n```\nfuruta_gym/   params\nexperiments/  cli_<command>.py\n```\n",
        encoding="utf-8",
    )
    for package, modules in {
        "furuta_gym": ("__init__", "params", "dynamics"),
        "experiments": ("cli_train", "cli_common"),
    }.items():
        (tmp_path / package).mkdir()
        for name in modules:
            (tmp_path / package / f"{name}.py").write_text("")
    assert missing_modules(readme, tmp_path) == [
        "furuta_gym/dynamics.py",
        "experiments/cli_common.py",
    ]
