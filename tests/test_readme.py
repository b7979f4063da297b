"""The Python examples of the README and of the site's pages run as written, and the Layout
page names every module."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
SITE = ROOT / "docs" / "site"
LAYOUT = SITE / "layout.md"
PAGES = [README, *sorted(SITE.glob("*.md"))]


def _python_blocks(page: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)


def test_the_pages_have_their_python_examples():
    # the env's usage and the custom scenario and policy, where a reader looks for them
    assert _python_blocks(SITE / "environments.md")
    assert _python_blocks(SITE / "protocol.md")


@pytest.mark.parametrize(
    "page", [p for p in PAGES if _python_blocks(p)], ids=lambda p: p.relative_to(ROOT).as_posix()
)
def test_python_examples_run(page):
    for block in _python_blocks(page):
        exec(compile(block, str(page), "exec"), {"__name__": "readme"})


PACKAGES = ("furuta_gym", "baselines", "agents", "experiments", "benchmarks")


def _layout(page: Path) -> dict[str, set[str]]:
    """The names the Modules block of the Layout ``page`` gives under each package's folder."""
    block = re.search(
        r"^## Modules\n\n```\n(.*?)```", page.read_text(encoding="utf-8"), re.S | re.M
    )
    assert block, f"{page.name} has no Modules block"
    names: dict[str, set[str]] = {}
    current = None
    for line in block.group(1).splitlines():
        head = re.match(r"^([\w/]+)/\s", line)
        if head:
            current = head.group(1)
        if current is not None:
            names.setdefault(current, set()).update(re.findall(r"[A-Za-z_][\w<>]*", line))
    return names


def missing_modules(page: Path, root: Path) -> list[str]:
    """The modules of the packages under ``root`` that the Layout ``page`` does not name."""
    layout = _layout(page)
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


def test_the_layout_page_lists_every_module():
    assert missing_modules(LAYOUT, ROOT) == []


def test_the_layout_check_reports_a_module_left_out(tmp_path):
    page = tmp_path / "layout.md"
    page.write_text(
        "# Layout\n\n## Modules\n\n```\nfuruta_gym/   params\nexperiments/cli/  train\n```\n",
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
    assert missing_modules(page, tmp_path) == [
        "furuta_gym/dynamics.py",
        "experiments/cli/common.py",
        "experiments/run/rollout.py",
    ]
