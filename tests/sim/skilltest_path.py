"""Make tests/skills/skilltest.py importable from other test folders."""

import sys
from pathlib import Path


def add_skilltest_path() -> None:
    here = str(Path(__file__).resolve().parents[1] / "skills")
    if here not in sys.path:
        sys.path.insert(0, here)
