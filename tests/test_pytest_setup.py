"""The test command itself: ``pytest`` starts with and without pytest-xdist."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_pytest_runs_without_xdist():
    """pyproject's addopts once held ``-n auto``, which pytest refuses without the plugin."""
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "no:xdist", "-q", "--collect-only"]
        + ["-W", "error::pytest.PytestUnknownMarkWarning", "tests/test_transforms.py"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "unrecognized arguments" not in done.stderr
