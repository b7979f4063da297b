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


def test_readme_section_rewrites_links():
    hooks = _hooks()
    text = hooks.readme_section("Training agents", {"#tuning": "protocol.md#x"}, level=1)
    assert text.startswith("# Training agents\n")
    assert "\n## Tuning\n" in text  # a subsection one level below
    assert "```sh" in text
    with pytest.raises(KeyError):
        hooks.readme_section("No such heading", {})
    link = re.compile(r"(!?\[[^\]]*\])\(([^)\s]+)\)")
    assert hooks._link(link.search("[t](#tuning)"), {"#tuning": "p.md#t"}) == "[t](p.md#t)"
    assert hooks._link(link.search("![f](docs/report/roa.png)"), {}) == (
        "![f](figures/report-roa.png)"
    )
    assert hooks._link(link.search("[CHANGELOG.md](CHANGELOG.md)"), {}) == "`CHANGELOG.md`"
    assert hooks._link(link.search("[the report](docs/report/report.md)"), {}) == (
        "the report (`docs/report/report.md` in the repository)"
    )
    assert hooks._link(link.search("[x](https://a.b/c)"), {}) == "[x](https://a.b/c)"
