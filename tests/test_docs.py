"""The API reference site's configuration and its generated pages (without building the site).

``make docs`` (and ``make test``) runs ``mkdocs build --strict``; these tests check, in a
fraction of a second, what the build relies on: a page for every package, a CLI page that
follows the ``furuta`` parser, and include markers that name what exists.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
SITE = ROOT / "docs" / "site"


def _hooks():
    spec = importlib.util.spec_from_file_location("furuta_site_hooks", SITE / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nav_files(nav) -> list[str]:
    out = []
    for entry in nav:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        out.extend(_nav_files(value) if isinstance(value, list) else [value])
    return out


def _config() -> dict:
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))


def _packages() -> list[str]:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    include = re.search(r"\[tool\.setuptools\.packages\.find\]\s*include = \[(.*?)\]", text, re.S)
    return [p.strip().strip('"').rstrip("*") for p in include.group(1).split(",") if p.strip()]


def test_every_package_has_an_api_page_in_the_nav():
    config = _config()
    assert config["strict"] is True
    assert config["docs_dir"] == "docs/site"
    files = _nav_files(config["nav"])
    blocks = {}
    for name in files:
        path = SITE / name
        if path.exists():
            for module in re.findall(r"^::: (\S+)", path.read_text(encoding="utf-8"), re.M):
                blocks[module] = name
    packages = _packages()
    assert {"furuta_gym", "baselines", "agents", "experiments"} <= set(packages)
    for package in packages:
        # the whole package, so a new module appears without editing the page
        assert package in blocks, f"no page of the nav documents {package} with '::: {package}'"


def test_nav_pages_exist_or_are_generated():
    hooks = _hooks()
    for name in _nav_files(_config()["nav"]):
        assert (SITE / name).exists() or name == hooks.CLI_PAGE, name
    assert not (SITE / hooks.CLI_PAGE).exists(), "the CLI page must be generated, not committed"


def test_cli_page_has_every_subcommand_help(monkeypatch):
    from experiments.cli import COMMANDS, build_parser

    hooks = _hooks()
    monkeypatch.setenv("COLUMNS", str(hooks.HELP_WIDTH))  # the page's width, for comparing
    parser = build_parser()
    subs = hooks.subcommands(parser)
    assert list(subs) == list(COMMANDS)
    page = hooks.cli_markdown(parser)
    assert parser.format_help().rstrip() in page
    sections = re.findall(r"^## furuta (\S+)$", page, re.M)
    assert sections == list(COMMANDS)
    for name, sub in subs.items():
        assert sub.format_help().rstrip() in page, name
    assert "--onnx" in page and "--roa" in page  # export-policy's and certify's own options
    monkeypatch.setenv("COLUMNS", "40")
    assert hooks.cli_markdown(parser) == page  # the terminal's width does not matter


def test_cli_page_follows_the_parser():
    hooks = _hooks()
    parser = argparse.ArgumentParser(prog="furuta")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("newcmd", description="a command added later").add_argument("--flag-x")
    page = hooks.cli_markdown(parser)
    assert re.findall(r"^## furuta (\S+)$", page, re.M) == ["newcmd"]
    assert "--flag-x" in page and "a command added later" in page


def test_include_markers_name_what_exists():
    hooks = _hooks()
    titles = hooks.readme_sections((ROOT / "README.md").read_text(encoding="utf-8"))
    seen = set()
    for page in SITE.rglob("*.md"):
        for kind, arg in hooks.INCLUDE.findall(page.read_text(encoding="utf-8")):
            seen.add(kind)
            if kind == "readme":
                assert arg in titles, f"{page.name}: the README has no section '{arg}'"
            else:
                assert hooks._object(arg).__doc__, f"{page.name}: {arg} has no docstring"
    assert seen == {"readme", "docstring", "docstring-text"}


def test_readme_section_rewrites_links(tmp_path, monkeypatch):
    hooks = _hooks()
    readme = tmp_path / "README.md"
    readme.write_text(
        "# x\n\n## Training agents\n\n```sh\n# not a heading\n```\n\nSee [t](#tuning) and "
        "[the page](docs/site/training.md#tuning).\n\n### Tuning\n\ntext\n\n## Next\n\nafter\n",
        encoding="utf-8",
    )
    monkeypatch.setattr(hooks, "README", readme)
    text = hooks.readme_section(
        "Training agents", {"#tuning": "protocol.md#x"}, level=1, relative=lambda s: "../" + s
    )
    assert text.startswith("# Training agents\n")
    assert "\n## Tuning\n" in text  # a subsection one level below
    assert "```sh\n# not a heading\n```" in text  # code is left alone
    assert "[t](protocol.md#x)" in text and "[the page](../training.md#tuning)" in text
    assert "after" not in text  # the section ends at the next heading of its level
    with pytest.raises(KeyError):
        hooks.readme_section("No such heading", {})
    link = hooks.LINK
    assert hooks._link(link.search("[t](#tuning)"), {"#tuning": "p.md#t"}) == "[t](p.md#t)"
    assert hooks._link(link.search("![f](docs/report/roa.png)"), {}) == (
        "![f](figures/report-roa.png)"
    )
    assert hooks._link(link.search("[CHANGELOG.md](CHANGELOG.md)"), {}) == "`CHANGELOG.md`"
    assert hooks._link(link.search("[the report](docs/report/report.md)"), {}) == (
        "the report (`docs/report/report.md` in the repository)"
    )
    assert hooks._link(link.search("[x](https://a.b/c)"), {}) == "[x](https://a.b/c)"
    assert hooks._link(link.search("[P](docs/site/protocol.md#leaderboards)"), {}) == (
        "[P](protocol.md#leaderboards)"
    )


def test_page_links_leaving_the_site_are_rewritten():
    hooks = _hooks()
    page = (
        "![fig](../reproduce.png) [r](../report/report.md) [s](../../experiments/x.json)\n"
        "[in](protocol.md#a) [a](#b) [u](https://a.b) [out](../../../elsewhere.md)\n"
        "```md\n[code](../report/report.md)\n```\n"
        "a [wrapped\nlink](../report/report.md) after the code\n"
    )
    out = hooks.page_links(page, "training.md")
    assert "![fig](figures/reproduce.png)" in out
    assert "r (`docs/report/report.md` in the repository)" in out
    assert "s (`experiments/x.json` in the repository)" in out
    # links inside the site, anchors, URLs and code are the strict build's to check
    assert "[in](protocol.md#a) [a](#b) [u](https://a.b) [out](../../../elsewhere.md)" in out
    assert "[code](../report/report.md)" in out
    assert "a wrapped\nlink (`docs/report/report.md` in the repository) after the code" in out
    deep = hooks.page_links("![f](../../report/x.png)", "api/agents.md", lambda s: "../" + s)
    assert deep == "![f](../figures/report-x.png)"
    # a README section: where the site includes it; a section no page includes: the file
    readme = "[l](../../README.md#leaderboards) [x](../../README.md#nowhere)"
    out = hooks.page_links(readme, "baselines.md", anchors={"#leaderboards": "protocol.md#lb"})
    assert out == "[l](protocol.md#lb) x (`README.md#nowhere` in the repository)"


def _links(page: Path, anchors: bool = False) -> list[str]:
    """The relative link targets of ``page`` outside code blocks (without their anchors)."""
    hooks = _hooks()
    out = []

    def collect(text: str) -> str:
        for _, target in hooks.LINK.findall(text):  # a link's text may wrap onto the next line
            path = target if anchors else target.partition("#")[0]
            if not target.startswith("#") and not re.match(r"[a-z]+:", target):
                out.append(path)
        return text

    hooks.outside_code(page.read_text(encoding="utf-8"), collect)
    return out


def _github_anchors(page: Path) -> set[str]:
    hooks = _hooks()
    return {hooks._slug(title) for title in hooks.readme_sections(page.read_text("utf-8"))}


def test_relative_links_work_on_github():
    # GitHub resolves a link from the page's folder: every target must be a file there, and
    # an anchor into a Markdown file one of its headings (as GitHub spells them)
    for page in [ROOT / "README.md", *sorted(SITE.rglob("*.md"))]:
        where = page.relative_to(ROOT)
        for link in _links(page, anchors=True):
            path, _, anchor = link.partition("#")
            target = (page.parent / path).resolve()
            assert target.exists(), f"{where} links to a missing {path}"
            assert ROOT in target.parents, f"{where} links out of the repository"
            if anchor and target.suffix == ".md":
                assert anchor in _github_anchors(target), f"{where}: no #{anchor} in {path}"


def test_the_readme_links_every_guide_page():
    hooks = _hooks()
    linked = {
        (ROOT / path).resolve().relative_to(SITE).as_posix()
        for path in _links(ROOT / "README.md")
        if path.startswith("docs/site/")
    }
    guide = [n for n in _nav_files(_config()["nav"]) if not n.startswith("api/")]
    missing = set(guide) - linked - {hooks.CLI_PAGE}  # the CLI page exists in the built site only
    assert not missing, f"the README does not link {sorted(missing)}"
