"""The project's modules import each other without circles, counting imports inside functions."""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

from tests.conftest import REPO

PACKAGES = ("roboreel", "baselines")


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in (REPO / package).rglob("*.py"):
            name = ".".join(path.relative_to(REPO).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


def _imported(node: ast.AST, module: str, is_package: bool) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if not isinstance(node, ast.ImportFrom):
        return []
    base = node.module or ""
    if node.level:  # a relative import: resolved against the importing module's package
        parts = module.split(".") if is_package else module.split(".")[:-1]
        base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
    return [base] + [f"{base}.{a.name}" for a in node.names]


def import_graph() -> dict[str, set[str]]:
    """module -> the project modules it imports anywhere in its body. A package's own submodules
    importing the package (``from roboreel.tasks import ...`` in ``roboreel.tasks.x``) are left out:
    the package's ``__init__`` runs first, so that edge cannot form a circle of half-made modules."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for module, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            for target in _imported(node, module, path.name == "__init__.py"):
                if target in modules and target != module and not module.startswith(target + "."):
                    graph[module].add(target)
    return graph


def test_no_module_imports_itself_through_another():
    try:
        order = list(graphlib.TopologicalSorter(import_graph()).static_order())
    except graphlib.CycleError as e:
        raise AssertionError(f"import circle: {' -> '.join(e.args[1])}; move what both need into a module of "
                             "its own") from None
    assert "roboreel.tasks.layout_error" in order and "baselines.pi05.weights_error" in order


def test_the_check_sees_a_circle_made_inside_functions():
    graph = import_graph()
    graph["roboreel.training.episodes"].add("roboreel.training.data")  # as a lazy import would
    try:
        graphlib.TopologicalSorter(graph).prepare()
    except graphlib.CycleError:
        return
    raise AssertionError("a circle was not seen")
