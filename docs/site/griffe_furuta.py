"""Griffe extension of the site: Sphinx roles as cross-references, missing docstrings warn.

The docstrings are numpydoc with reStructuredText roles (``:func:`x```), which Markdown
would show verbatim. On every package loaded for the site this extension

* rewrites a role naming an object of this project as a mkdocs-autorefs cross-reference
  (``[`x`][furuta_gym.x]``), resolved in the docstring's own scope as Python would, so a
  reference to an object that does not exist fails ``mkdocs build --strict``; a role naming
  anything else (numpy, Gymnasium, SB3) or a private object (not on the site) becomes
  plain code;
* warns (and so fails the strict build) for every public module, class or function
  without a docstring, except a method that overrides one documented in a base class: of
  the project, or of another library (``reset``, ``step``, ``close`` of a Gymnasium env or
  an SB3 VecEnv: documented there), and a module's ``main`` entry point (``python -m``),
  which its module's docstring documents.
"""

from __future__ import annotations

import builtins
import re
from typing import Any

import griffe

#: The project's packages: roles naming their objects become links.
PACKAGES = ("furuta_gym", "baselines", "agents", "experiments", "benchmarks")

ROLE = re.compile(r":(?:mod|class|func|meth|attr|data|obj|exc|const):`(~?)([^`<>]+)`")

logger = griffe.logger


def _target(obj: griffe.Object, name: str) -> str | None:
    """The full path of ``name`` as seen from ``obj``, if it is an object of this project.

    A bare name that resolves nowhere (a renamed function, a typo) is a broken reference:
    it is returned as is, under the docstring's module, so that autorefs reports it. A
    dotted name that does not start in scope is another library's (``gymnasium.Env``).
    """
    head, _, rest = name.partition(".")
    if head in PACKAGES:
        return name
    scope: Any = obj
    while scope is not None:
        try:
            path = scope.resolve(head)
        except griffe.NameResolutionError:
            scope = scope.parent
            continue
        full = f"{path}.{rest}" if rest else path
        return full if full.split(".")[0] in PACKAGES else None
    if not rest and name not in dir(builtins):
        return f"{obj.module.path}.{name}"
    return None


def _rewrite(obj: griffe.Object, text: str) -> str:
    def link(match: re.Match[str]) -> str:
        tilde, name = match.groups()
        name = name.strip()
        bare = name.removesuffix("()")
        shown = (bare.rsplit(".", 1)[-1] + name[len(bare) :]) if tilde else name
        full = _target(obj, bare)
        private = full is not None and any(part.startswith("_") for part in full.split("."))
        return f"[`{shown}`][{full}]" if full and not private else f"`{shown}`"

    return ROLE.sub(link, text)


def _public(name: str) -> bool:
    return not name.startswith("_")


def _external_base(cls: griffe.Class) -> bool:
    """Whether a base class of ``cls`` (or of its project bases) is another library's."""
    for base in cls.bases:
        path = getattr(base, "canonical_path", str(base))
        if path.split(".")[0] not in PACKAGES and path not in ("object", "Protocol"):
            return True
    return any(_external_base(b) for b in cls.resolved_bases if isinstance(b, griffe.Class))


def _documented_above(cls: griffe.Class, name: str) -> bool:
    """Whether a project base class of ``cls`` documents a member ``name`` (an override)."""
    for base in cls.resolved_bases:
        if not isinstance(base, griffe.Class):
            continue
        member = base.members.get(name)
        if member is not None and not member.is_alias and member.docstring is not None:
            return True
        if _documented_above(base, name):
            return True
    return False


def _walk(obj: griffe.Object, check: bool) -> None:
    if obj.docstring is not None:
        obj.docstring.value = _rewrite(obj, obj.docstring.value)
    elif check and (obj.is_module or obj.is_class or obj.is_function):
        owner = obj.parent
        inherited = (
            obj.is_function
            and isinstance(owner, griffe.Class)
            and (_external_base(owner) or _documented_above(owner, obj.name))
        )
        # a script's entry point, ``main(argv)``: its module's docstring is its --help
        entry = obj.is_function and obj.name == "main" and bool(owner and owner.docstring)
        if not inherited and not entry:
            where = f"{obj.relative_filepath}:{obj.lineno or 1}"
            logger.warning(f"{where}: {obj.path} has no docstring")
    for name, member in obj.members.items():
        if member.is_alias:
            continue
        public = _public(name) and check
        if member.is_module or member.is_class or member.is_function or member.is_attribute:
            _walk(member, public and not member.is_attribute)


class FurutaDocs(griffe.Extension):
    """Rewrite roles and check docstrings once a package is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Walk the package just loaded: every module, class, function and attribute."""
        if pkg.name in PACKAGES:
            _walk(pkg, check=True)
