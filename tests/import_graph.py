"""The project's import graph, function-level imports included (issue 25).

Every module of the five packages is parsed with :mod:`ast`; every ``import``
and ``from ... import`` statement anywhere in it (module level, inside
functions, under ``if``/``try``) is an edge. ``from pkg import name`` is an edge
to ``pkg.name`` when that is a module of the project, else to ``pkg`` (its
``__init__``). Run as a script it prints the module cycles and the package
edges::

    python tests/import_graph.py
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The project's packages, lowest layer first.
PACKAGES = ("furuta_gym", "baselines", "agents", "experiments", "benchmarks")
#: Which packages each package may import (besides itself).
ALLOWED = {
    "furuta_gym": set(),
    "baselines": {"furuta_gym"},
    "agents": {"furuta_gym", "baselines"},
    "experiments": {"furuta_gym", "baselines", "agents", "benchmarks"},
    "benchmarks": {"furuta_gym", "baselines", "agents"},
}


def module_files(root: Path = ROOT) -> dict[str, Path]:
    """Map every project module's dotted name to its file.

    Parameters
    ----------
    root : Path
        The repository root.

    Returns
    -------
    dict of str to Path
        ``"experiments.cli"`` → ``experiments/cli.py``; a package's ``__init__.py``
        is named by the package (``"furuta_gym"``).
    """
    files = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            files[".".join(parts)] = path
    return files


def _imported(node: ast.AST, module: str, is_package: bool, modules: Iterable[str]) -> set[str]:
    """The project modules one import statement imports."""
    known = set(modules)
    targets: set[str] = set()
    if isinstance(node, ast.Import):
        for alias in node.names:
            targets.add(alias.name)
    elif isinstance(node, ast.ImportFrom):
        if node.level:  # relative: resolve against this module's package
            base = module.split(".") if is_package else module.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            prefix = ".".join(base + ([node.module] if node.module else []))
        else:
            prefix = node.module or ""
        for alias in node.names:
            sub = f"{prefix}.{alias.name}"
            targets.add(sub if sub in known else prefix)
    result = set()
    for target in targets:
        # `import a.b.c` of a name that is not a module: its longest module prefix.
        parts = target.split(".")
        while parts and ".".join(parts) not in known:
            parts.pop()
        if parts:
            result.add(".".join(parts))
    result.discard(module)
    return result


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Every project module and the project modules it imports anywhere in its body.

    Parameters
    ----------
    root : Path
        The repository root.

    Returns
    -------
    dict of str to set of str
        Module name → names of the modules it imports (function-level included).
    """
    files = module_files(root)
    graph: dict[str, set[str]] = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        edges: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges |= _imported(node, module, is_package, files)
        graph[module] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The graph's strongly connected components of more than one node (Tarjan).

    Parameters
    ----------
    graph : dict of str to set of str
        Node → successors.

    Returns
    -------
    list of list of str
        Each cycle's nodes, sorted; the list sorted. Empty when the graph is acyclic.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph.get(node, ())):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for node in sorted(graph):
        if node not in index:
            visit(node)
    return sorted(found)


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """The module graph collapsed onto the top-level packages (self-edges dropped)."""
    packages: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for module, targets in graph.items():
        source = module.split(".")[0]
        packages[source] |= {t.split(".")[0] for t in targets} - {source}
    return packages


def package_edges(graph: dict[str, set[str]]) -> set[tuple[str, str, str, str]]:
    """Every cross-package import as (source package, target package, module, imported)."""
    return {
        (module.split(".")[0], target.split(".")[0], module, target)
        for module, targets in graph.items()
        for target in targets
        if module.split(".")[0] != target.split(".")[0]
    }


def main() -> int:
    """Print the module cycles and the package edges; exit 1 if there is a cycle."""
    graph = import_graph()
    module_cycles = cycles(graph)
    for cycle in module_cycles:
        print("module cycle:", " ↔ ".join(cycle))
    for source, targets in package_graph(graph).items():
        print(f"{source} imports {', '.join(sorted(targets)) or 'nothing of the project'}")
    for cycle in cycles(package_graph(graph)):
        print("package cycle:", " ↔ ".join(cycle))
    return 1 if module_cycles else 0


if __name__ == "__main__":
    raise SystemExit(main())
