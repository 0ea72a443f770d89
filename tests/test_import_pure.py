"""The core package imports without pybullet: the simulator stays at the edge."""

import subprocess
import sys

PROBE = r"""
import sys
sys.modules["pybullet"] = None
sys.modules["pybullet_data"] = None
import drawbot
import drawbot.bt.loader, drawbot.bt.snapshots, drawbot.bt.render, drawbot.report
import drawbot.config.scene, drawbot.config.run
import drawbot.motion.planner, drawbot.motion.timing, drawbot.grasps, drawbot.pen_model
assert "drawbot.cli.exec" not in sys.modules, "import drawbot must not load the CLI"
assert "skills" not in sys.modules and "sim" not in sys.modules
print("ok")
"""


def test_drawbot_imports_without_pybullet() -> None:
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_no_module_under_drawbot_or_skills_imports_pybullet() -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    offenders = []
    for pkg in ("drawbot", "skills"):
        for path in (root / pkg).rglob("*.py"):
            for line in path.read_text().splitlines():
                stripped = line.strip()
                if stripped.startswith(("import pybullet", "from pybullet")):
                    offenders.append(f"{path.relative_to(root)}: {stripped}")
    assert offenders == []
