"""No import cycle, function-level imports included, and the packages' layers (issue 25)."""

import importlib.util
import sys
from pathlib import Path

_spec = importlib.util.spec_from_file_location(
    "import_graph", Path(__file__).resolve().parent / "import_graph.py"
)
import_graph = importlib.util.module_from_spec(_spec)
sys.modules["import_graph"] = import_graph  # dataclasses and annotations look it up
_spec.loader.exec_module(import_graph)


def test_the_graph_sees_function_level_and_relative_imports(tmp_path):
    # A toy project: a function-level import and a relative one, making a cycle.
    pkg = tmp_path / "furuta_gym"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from furuta_gym.b import g\n    return g\n")
    (pkg / "b.py").write_text("from . import a\n\ndef g():\n    return a\n")
    for other in import_graph.PACKAGES[1:]:
        (tmp_path / other).mkdir()
    graph = import_graph.import_graph(tmp_path)
    assert graph["furuta_gym.a"] == {"furuta_gym.b"}
    assert graph["furuta_gym.b"] == {"furuta_gym.a"}
    assert import_graph.cycles(graph) == [["furuta_gym.a", "furuta_gym.b"]]


def test_the_graph_covers_every_module():
    graph = import_graph.import_graph()
    assert {"furuta_gym", "experiments.cli", "experiments.studies.ablation"} <= set(graph)
    # A function-level import the graph must see: cli.compare's run() imports the pipeline.
    assert "experiments.pipeline" in graph["experiments.cli.compare"]


def test_no_import_cycle_between_modules():
    assert import_graph.cycles(import_graph.import_graph()) == []


def test_packages_import_only_lower_layers():
    graph = import_graph.import_graph()
    upward = {
        (source, target, module)
        for source, target, module, _ in import_graph.package_edges(graph)
        if target not in import_graph.ALLOWED[source]
    }
    assert upward == set()


def test_no_package_cycle():
    packages = import_graph.package_graph(import_graph.import_graph())
    assert import_graph.cycles(packages) == []


def test_the_errors_come_from_experiments_errors():
    # experiments.cli and executors re-export them for old callers; the project's modules
    # import them from the module that imports nothing, so no library module needs the CLI.
    import ast

    wrong = []
    for module, path in import_graph.module_files().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module in (
                "experiments.cli",
                "experiments.run.executors",
            ):
                names = {a.name for a in node.names} & {"UsageError", "JobFailed"}
                if names:
                    wrong.append(f"{module}:{node.lineno} {', '.join(sorted(names))}")
    assert wrong == []
