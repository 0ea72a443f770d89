"""The core package imports without pybullet, and imports follow the layers of DESIGN.md.

Layers: ``drawbot/`` (pure) <- ``sim/`` (the only pybullet code) <- ``skills/``; the
composition root ``drawbot/cli`` and ``drawbot/bench`` may import everything and nothing
imports it. The rules are checked on every import statement of every module, read with
``ast`` (module level, function-local and ``TYPE_CHECKING`` blocks alike).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("drawbot", "skills", "sim")
COMPOSITION_ROOT = ("drawbot.cli", "drawbot.bench")

PROBE = r"""
import sys
sys.modules["pybullet"] = None
sys.modules["pybullet_data"] = None
import drawbot
import drawbot.bt.loader, drawbot.bt.snapshots, drawbot.bt.render, drawbot.report
import drawbot.config.scene, drawbot.config.run
import drawbot.trajectory.moves, drawbot.trajectory.timing, drawbot.grasping.grasp, drawbot.pen_model
import drawbot.interfaces, drawbot.perception.rack
import drawbot.recording.content, drawbot.recording.folder, drawbot.recording.writer, drawbot.recording.urdf
import drawbot.recording.readback
assert "drawbot.cli.exec" not in sys.modules, "import drawbot must not load the CLI"
assert "skills" not in sys.modules and "sim" not in sys.modules
print("ok")
"""


def test_drawbot_imports_without_pybullet() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def module_name(path: Path) -> str:
    """``drawbot/cli/exec.py`` -> ``drawbot.cli.exec``; a package's ``__init__`` is the package."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_names(path: Path) -> Iterator[tuple[int, str]]:
    """(line, absolute module name) of every import in the file, at any depth.

    ``from a import b`` yields ``a.b`` as well as ``a`` (``b`` may be a submodule, as in
    ``from drawbot import cli``); relative imports are resolved against the module."""
    module = module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            yield node.lineno, origin
            for alias in node.names:
                yield node.lineno, f"{origin}.{alias.name}"


def within(name: str, *prefixes: str) -> bool:
    """Whether module ``name`` is one of ``prefixes`` or inside one of them."""
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def layer_violations(importer: str, imported: str) -> list[str]:
    """Why ``importer`` may not import ``imported`` (empty when it may)."""
    rules = []
    in_root = within(importer, *COMPOSITION_ROOT)
    if within(importer, "drawbot") and not in_root and within(imported, "sim", "skills"):
        rules.append("drawbot/ outside cli and bench must not import sim or skills")
    if not in_root and within(imported, *COMPOSITION_ROOT):
        rules.append("nothing outside drawbot/cli and drawbot/bench imports them")
    if within(importer, "sim") and within(imported, "skills"):
        rules.append("sim/ must not import skills")
    if not within(importer, "sim") and within(imported, "pybullet", "pybullet_data", "pybullet_utils"):
        rules.append("only sim/ imports pybullet")
    return rules


def offenders() -> list[str]:
    found = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            importer = module_name(path)
            seen: set[tuple[int, str]] = set()
            for line, imported in imported_names(path):
                for rule in layer_violations(importer, imported):
                    if (line, rule) not in seen:
                        seen.add((line, rule))
                        found.append(f"{path.relative_to(ROOT)}:{line}: imports {imported} ({rule})")
    return found


def test_imports_follow_the_layers() -> None:
    found = offenders()
    assert not found, "imports against the layers of DESIGN.md:\n" + "\n".join(found)


def test_the_rules_catch_each_kind_of_offender() -> None:
    assert layer_violations("drawbot.perception.rack", "sim.rack")
    assert layer_violations("drawbot.report.sections", "drawbot.cli.summary")
    assert layer_violations("sim.session", "skills.context")
    assert layer_violations("sim.plant", "drawbot.bench.sweep")
    assert layer_violations("skills.detect", "drawbot.cli")
    assert layer_violations("skills.draw", "pybullet")
    assert layer_violations("drawbot.cli.runner", "pybullet")
    assert not layer_violations("drawbot.cli.runner", "sim.session")
    assert not layer_violations("drawbot.bench.perception", "skills.detect")
    assert not layer_violations("skills.context", "sim.belief")
    assert not layer_violations("sim.camera", "pybullet")
    assert not layer_violations("drawbot.report.sections", "drawbot.report.wording")


def test_from_imports_name_the_module_and_what_it_takes() -> None:
    names = {name for _, name in imported_names(ROOT / "drawbot" / "cli" / "summary.py")}
    assert "drawbot.report.wording.touch_text" in names and "drawbot.report.wording" in names
