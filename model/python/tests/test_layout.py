"""The package's import graph, read from the source (every import, also those inside functions):
no module imports itself through others, and the parts depend one way only, ``net`` ← ``training``
← ``diagnostics`` (the network knows nothing of its training, and neither knows the probes)."""

from __future__ import annotations

import ast
import unittest
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "gyrofuse_py"

LAYERS = ("gyrofuse_py.net", "gyrofuse_py.training", "gyrofuse_py.diagnostics")
"""Each may import from the ones before it, never from the ones after."""


def import_graph(package: Path) -> dict[str, set[str]]:
    """Module → the package's modules it imports (``from . import x`` counts as importing ``x``)."""
    paths = {}
    for path in package.rglob("*.py"):
        parts = path.relative_to(package.parent).with_suffix("").parts
        paths[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for name, path in paths.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = here.split(".")[: len(here.split(".")) - node.level + 1] if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                for alias in node.names:
                    deps.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in paths else target)
            elif isinstance(node, ast.Import):
                deps.update(alias.name for alias in node.names)
        graph[name] = {d for d in deps if d in paths and d != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every cycle a depth-first walk meets, each as the modules along it (first = last)."""
    found, state = [], {}

    def walk(node: str, stack: list[str]) -> None:
        state[node] = "open"
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                found.append(stack[stack.index(dep):] + [dep])
            elif dep not in state:
                walk(dep, stack)
        stack.pop()
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            walk(node, [])
    return found


def layer(module: str) -> int | None:
    return next((i for i, prefix in enumerate(LAYERS) if module == prefix or module.startswith(prefix + ".")), None)


class ImportGraphTest(unittest.TestCase):
    def test_the_graph_sees_the_modules(self):
        graph = import_graph(PACKAGE)
        self.assertIn("gyrofuse_py.net.model", graph["gyrofuse_py.training.train"])
        self.assertIn("gyrofuse_py.training.checkpoint", graph["gyrofuse_py.training.predict"])

    def test_no_cycle(self):
        self.assertEqual(cycles(import_graph(PACKAGE)), [])

    def test_a_cycle_is_found(self):
        graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
        self.assertEqual(cycles(graph), [["a", "b", "c", "a"]])

    def test_parts_depend_one_way(self):
        graph = import_graph(PACKAGE)
        upward = sorted(
            f"{module} imports {dep}"
            for module, deps in graph.items()
            for dep in deps
            if layer(module) is not None and layer(dep) is not None and layer(dep) > layer(module)
        )
        self.assertEqual(upward, [])


if __name__ == "__main__":
    unittest.main()
