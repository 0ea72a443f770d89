"""The simulator's scratch mesh files do not outlive the process that wrote them."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path


def test_the_mesh_cache_is_removed_when_the_process_exits() -> None:
    code = ("from sim.bodies import _write_obj; from pathlib import Path; "
            "print(Path(_write_obj(['v 0 0 0', 'v 1 0 0', 'v 0 1 0', 'f 1 2 3'])).parent)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    folder = Path(out.stdout.strip().splitlines()[-1])
    assert folder.name.startswith("drawbot-meshes-"), out.stdout
    assert not folder.exists()
