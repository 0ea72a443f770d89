"""The modules of ``sim`` import each other without a circle, counting every import: at the
top, inside functions and under TYPE_CHECKING."""

from __future__ import annotations

import ast
from pathlib import Path

SIM = Path(__file__).resolve().parents[2] / "sim"


def _imports(path: Path) -> set[str]:
    """The ``sim`` modules ``path`` imports, anywhere in it."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module == "sim":
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("sim."):
            out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            out |= {a.name.split(".")[1] for a in node.names if a.name.startswith("sim.")}
    return out - {path.stem}


def test_no_module_of_sim_reaches_itself_through_its_imports() -> None:
    graph = {path.stem: _imports(path) for path in SIM.glob("*.py")}
    circles = []
    for start in graph:
        seen: set[str] = set()
        todo = list(graph[start])
        while todo:
            module = todo.pop()
            if module == start:
                circles.append(start)
                break
            if module not in seen:
                seen.add(module)
                todo += graph.get(module, set())
    assert circles == [], f"import circles through: {sorted(circles)}"
