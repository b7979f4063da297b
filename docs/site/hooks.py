"""MkDocs hooks of the site: the pages generated at build time, so nothing committed drifts.

The guide pages are the Markdown files of ``docs/site/``, written to read on GitHub as well:
their links into the repository are relative to the page (``../report/report.md``,
``../reproduce.png``), and the README links into them (``docs/site/training.md``).

* ``cli.md``: every ``furuta`` command's ``--help``, from the argparse parser of
  :func:`experiments.cli.build_parser` (:func:`cli_markdown`).
* ``<!-- readme: HEADING -->`` in a page: the README's section under that heading, with its
  subsections (:func:`readme_section`), its links into the repository rewritten to the site;
  the page's title if it comes first, a section of the page otherwise.
  A heading the README no longer has fails the build.
* ``<!-- docstring: module.Class -->``: that object's docstring as Markdown (the
  Gymnasium-style sections of the env classes); ``<!-- docstring-text: module -->`` as a
  preformatted block (the metrics' formulas).
* A page's own links to files outside ``docs/site/`` (:func:`page_links`): a figure to the
  site's copy, any other file named as a path of the repository (the site does not hold it).
* The figures (``docs/*.png``, ``docs/report/*.png``) are copied into the site.
"""

from __future__ import annotations

import argparse
import inspect
import logging
import os
import posixpath
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
CLI_PAGE = "cli.md"
HELP_WIDTH = 100  # columns of the --help texts on the CLI page, whatever the terminal
FIGURES = ("docs/*.png", "docs/report/*.png")

log = logging.getLogger("mkdocs.hooks.furuta")

INCLUDE = re.compile(r"<!-- (readme|docstring|docstring-text): (.+?) -->")
ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
LINK = re.compile(r"(!?\[[^\]]*\])\(([^)\s]+)\)")
SITE_PREFIX = "docs/site/"  # the site's pages, from the repository's root


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommand parsers of ``parser``, by name, in the order ``--help`` lists them."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_markdown(parser: argparse.ArgumentParser | None = None) -> str:
    """The CLI page: ``furuta --help``, then one section per subcommand with its ``--help``.

    Parameters
    ----------
    parser : argparse.ArgumentParser, optional
        The parser to document; :func:`experiments.cli.build_parser`'s by default.

    Returns
    -------
    str
        Markdown, one ``## furuta NAME`` section per subcommand.
    """
    if parser is None:
        from experiments.cli import build_parser

        parser = build_parser()
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(HELP_WIDTH)  # argparse wraps at the terminal's width
    try:
        helps = {name: sub.format_help() for name, sub in subcommands(parser).items()}
        top = parser.format_help()
    finally:
        if columns is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = columns
    parts = [
        "# The `furuta` command line\n",
        "Generated when the site is built, from the argparse parser of "
        "[`experiments.cli.build_parser`][experiments.cli.build_parser]: each section is "
        "the command's `--help`, word for word.\n",
        "```text\n" + top.rstrip() + "\n```\n",
    ]
    for name, text in helps.items():
        parts.append(f"## furuta {name}\n")
        parts.append("```text\n" + text.rstrip() + "\n```\n")
    return "\n".join(parts)


def _slug(text: str) -> str:
    """GitHub's anchor of a heading (what the README's own links use)."""
    text = re.sub(r"[^\w\- ]", "", text.strip().lower())
    return text.replace(" ", "-")


def _site_slug(text: str) -> str:
    """The anchor MkDocs gives the heading (Python-Markdown's toc, on the rendered text)."""
    from markdown.extensions.toc import slugify

    return slugify(text.replace("`", ""), "-")


def readme_sections(text: str) -> dict[str, tuple[int, int, int]]:
    """Heading -> (level, first line, end line) of every README section outside code blocks."""
    lines = text.splitlines()
    heads: list[tuple[str, int, int]] = []
    fenced = False
    for i, line in enumerate(lines):
        if line.startswith("```"):
            fenced = not fenced
        m = None if fenced else re.match(r"(#{1,6}) (.+)", line)
        if m:
            heads.append((m.group(2).strip(), len(m.group(1)), i))
    out = {}
    for k, (title, level, start) in enumerate(heads):
        end = next((s for _, lv, s in heads[k + 1 :] if lv <= level), len(lines))
        out[title] = (level, start, end)
    return out


def outside_code(markdown: str, change: Callable[[str], str]) -> str:
    """``markdown`` with ``change`` applied to each stretch outside its fenced code blocks.

    A stretch is whole (not line by line), so a link whose text wraps onto the next line is
    one match.
    """
    out, stretch, fenced = [], [], False
    for line in markdown.splitlines(keepends=True):
        if line.startswith("```"):
            if not fenced:
                out.append(change("".join(stretch)))
                stretch = []
            fenced = not fenced
            out.append(line)
        elif fenced:
            out.append(line)
        else:
            stretch.append(line)
    out.append(change("".join(stretch)))
    return "".join(out)


def _same(link: str) -> str:
    """A site link as it is (for a page at the top of the site)."""
    return link


def _repo_link(text: str, target: str, relative: Callable[[str], str] = _same) -> str:
    """The site's form of a link to ``target``, a path from the repository's root.

    A page of the site (``docs/site/...``) and a figure (``docs/*.png``, ``docs/report/*.png``,
    copied into the site by :func:`on_files`) become links for the page, through ``relative``;
    another file of the repository (CHANGELOG.md, the committed report) is named instead: the
    site does not hold it.
    """
    path, hash_, frag = target.partition("#")
    if path.startswith(SITE_PREFIX):
        return f"{text}({relative(path.removeprefix(SITE_PREFIX) + hash_ + frag)})"
    if path.endswith(".png") and path.startswith("docs/"):
        return f"{text}({relative('figures/' + path.removeprefix('docs/').replace('/', '-'))})"
    label = text.lstrip("!")[1:-1]
    if label.strip("`") == target:
        return f"`{target}`"
    return f"{label} (`{target}` in the repository)"


def _link(
    match: re.Match[str], anchors: dict[str, str], relative: Callable[[str], str] = _same
) -> str:
    """A README link as the site's: anchors to the page holding them, the rest by
    :func:`_repo_link`.

    A README anchor that no page includes stays as it is, so the strict build reports it.
    """
    text, target = match.groups()
    if re.match(r"[a-z]+:", target):
        return match.group(0)
    if target.startswith("#"):
        return f"{text}({anchors.get(target, target)})"
    return _repo_link(text, target, relative)


def page_links(
    markdown: str,
    here: str,
    relative: Callable[[str], str] = _same,
    anchors: dict[str, str] | None = None,
) -> str:
    """A page's own links to files outside the site, rewritten by :func:`_repo_link`.

    A link to a README section (``../../README.md#leaderboards``) goes to the page that
    includes it, through ``anchors``.

    Parameters
    ----------
    markdown : str
        The page's Markdown, as committed.
    here : str
        The page's path in the site (``training.md``, ``api/agents.md``).
    relative : callable
        A site path (``figures/x.png``) -> the link from this page.
    anchors : dict, optional
        README anchor (``#leaderboards``) -> the link to it from this page.

    Returns
    -------
    str
        The Markdown with every link that leaves ``docs/site/`` rewritten; links inside the
        site, anchors, URLs and code blocks are left as they are (the strict build checks
        them).
    """
    base = posixpath.dirname(SITE_PREFIX + here)

    def one(match: re.Match[str]) -> str:
        text, target = match.groups()
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            return match.group(0)
        path, hash_, frag = target.partition("#")
        resolved = posixpath.normpath(posixpath.join(base, path))
        if resolved.startswith(SITE_PREFIX) or resolved.startswith(".."):
            return match.group(0)
        if resolved == README.name and hash_ and anchors and hash_ + frag in anchors:
            return f"{text}({anchors[hash_ + frag]})"
        return _repo_link(text, resolved + hash_ + frag, relative)

    return outside_code(markdown, lambda text: LINK.sub(one, text))


def readme_section(
    heading: str,
    anchors: dict[str, str],
    level: int = 1,
    relative: Callable[[str], str] = _same,
) -> str:
    """The README's section ``heading`` with its subsections, its top heading at ``level``.

    Parameters
    ----------
    heading : str
        The heading's text, as in the README (without the ``#``).
    anchors : dict
        README anchor -> the site's link for it (page and anchor).
    level : int
        Markdown level of the section's own heading on the page.
    relative : callable
        A site path (``training.md``, ``figures/x.png``) -> the link from the page.

    Returns
    -------
    str
        The section's Markdown.

    Raises
    ------
    KeyError
        If the README has no such heading.
    """
    text = README.read_text(encoding="utf-8")
    level0, start, end = readme_sections(text)[heading]
    lines = text.splitlines()[start:end]
    shift = level - level0
    out, fenced = [], False
    for line in lines:
        if line.startswith("```"):
            fenced = not fenced
        if not fenced:
            m = re.match(r"(#{1,6}) (.+)", line)
            if m:
                line = "#" * max(1, len(m.group(1)) + shift) + " " + m.group(2)
        out.append(line)
    section = "\n".join(out) + "\n"
    return outside_code(section, lambda s: LINK.sub(lambda m: _link(m, anchors, relative), s))


def _object(path: str) -> Any:
    """The module, or the module's attribute, at the dotted ``path``."""
    import importlib

    try:
        return importlib.import_module(path)
    except ModuleNotFoundError:
        module, _, name = path.rpartition(".")
        return getattr(importlib.import_module(module), name)


def docstring_markdown(path: str, level: int = 2, text: bool = False) -> str:
    """The docstring of the object at ``path`` as Markdown, its ``##`` headings at ``level``.

    With ``text=True`` the docstring is one preformatted block instead (column layouts such
    as :mod:`furuta_gym.metrics`'s formulas).
    """
    doc = inspect.cleandoc(_object(path).__doc__ or "")
    doc = ROLE.sub(lambda m: m.group(1) if text else f"`{m.group(1)}`", doc)
    if text:
        return "```text\n" + doc.replace("``", "") + "\n```\n"
    return re.sub(r"^## ", "#" * level + " ", doc, flags=re.M) + "\n"


def _anchors(config: Any) -> dict[str, str]:
    """Where each included README heading lands on the site: ``#slug`` -> ``page.md#slug``."""
    out: dict[str, str] = {}
    docs = Path(config["docs_dir"])
    titles = readme_sections(README.read_text(encoding="utf-8"))
    for page in sorted(docs.rglob("*.md")):
        for kind, arg in INCLUDE.findall(page.read_text(encoding="utf-8")):
            if kind != "readme" or arg not in titles:
                continue
            _, start, end = titles[arg]
            rel = page.relative_to(docs).as_posix()
            for title, (_, s, _e) in titles.items():
                if start <= s < end:
                    out["#" + _slug(title)] = f"{rel}#{_site_slug(title)}"
    return out


# --- mkdocs events ----------------------------------------------------------------------


def on_files(files: Any, config: Any) -> Any:
    """Add the generated CLI page and the figures to the site."""
    from mkdocs.structure.files import File

    files.append(File.generated(config, CLI_PAGE, content=cli_markdown()))
    for pattern in FIGURES:
        for png in sorted(ROOT.glob(pattern)):
            uri = "figures/" + png.relative_to(ROOT / "docs").as_posix().replace("/", "-")
            files.append(File.generated(config, uri, abs_src_path=str(png)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Rewrite the page's links out of the site; replace its include markers by what they name."""
    anchors = _anchors(config)
    here = page.file.src_uri

    def relative(link: str) -> str:
        target, _, frag = link.partition("#")
        if target == here:
            return "#" + frag if frag else posixpath.basename(here)
        depth = here.count("/")
        return "../" * depth + link

    local = {k: relative(v) for k, v in anchors.items()}
    markdown = page_links(markdown, here, relative, local)

    def include(match: re.Match[str]) -> str:
        kind, arg = match.groups()
        if kind.startswith("docstring"):
            return docstring_markdown(arg, text=kind == "docstring-text")
        try:
            level = 1 if not markdown[: match.start()].strip() else 2  # the page's title?
            return readme_section(arg, local, level, relative)
        except KeyError:
            log.warning(f"{here}: the README has no section '{arg}'")
            return ""

    return INCLUDE.sub(include, markdown)
