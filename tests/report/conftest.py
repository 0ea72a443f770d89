"""Fixtures of the report tests: a synthetic run folder (see reportfolder.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from reportfolder import write_run_folder


@pytest.fixture
def run_folder(tmp_path: Path) -> Path:
    return write_run_folder(tmp_path / "run")
