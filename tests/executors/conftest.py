"""A local Ray instance for the Ray executor tests, started once and removed afterwards.

Ray turns token authentication on by default (2.59 for local instances, 2.61 for all)
and writes the token into the home folder. ``tests/conftest.py`` sets
``RAY_AUTH_MODE=disabled`` before any test module imports ray (Ray 2.61 reads it at
import time), so a test run leaves nothing there; the fixture asserts it. The
session folder goes into a private temporary folder (short: Ray's socket paths must stay
under the 107-character limit) that is deleted at the end.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def ray_instance() -> Iterator[object]:
    ray = pytest.importorskip("ray", reason="ray is not installed: pip install -e '.[dev,ray]'")
    assert os.environ.get("RAY_AUTH_MODE") == "disabled", "tests/conftest.py did not run first"
    home_ray = Path.home() / ".ray"
    home_before = _listing(home_ray)
    session = tempfile.mkdtemp(prefix="gd-ray-", dir="/tmp")
    ray.init(num_cpus=2, include_dashboard=False, _temp_dir=session, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()
        shutil.rmtree(session, ignore_errors=True)
    assert _listing(home_ray) == home_before, f"Ray wrote into {home_ray}"


def _listing(folder: Path) -> list[tuple[str, int]] | None:
    """Every file below ``folder`` with its size, or None when it does not exist."""
    if not folder.exists():
        return None
    return sorted((str(p), p.stat().st_size) for p in folder.rglob("*") if p.is_file())
