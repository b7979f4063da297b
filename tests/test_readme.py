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
        head = re.match(r"^([\w/]+)/\s", line)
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
        for path in sorted((root / package).rglob("*.py")):
            name = path.stem
            if name == "__init__" and path.parent == root / package:
                continue
            folder = path.parent.relative_to(root).as_posix()  # "experiments/cli"
            if name not in layout.get(folder, set()) and name != "__init__":
                missing.append(path.relative_to(root).as_posix())
    return missing


def test_readme_layout_lists_every_module():
    assert missing_modules(README, README.parent) == []


def test_the_layout_check_reports_a_module_left_out(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(
        "## Layout\n\n```\nfuruta_gym/   params\nexperiments/cli/  train\n```\n",
        encoding="utf-8",
    )
    for folder, modules in {
        "furuta_gym": ("__init__", "params", "dynamics"),
        "experiments": ("__init__",),
        "experiments/cli": ("__init__", "train", "common"),
        "experiments/run": ("__init__", "rollout"),
    }.items():
        (tmp_path / folder).mkdir(parents=True)
        for name in modules:
            (tmp_path / folder / f"{name}.py").write_text("")
    assert missing_modules(readme, tmp_path) == [
        "furuta_gym/dynamics.py",
        "experiments/cli/common.py",
        "experiments/run/rollout.py",
    ]
