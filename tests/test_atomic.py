"""Atomic writes give files and folders the modes a plain create would (the umask's)."""

from __future__ import annotations

import os
import stat

import pytest

from graspdata.atomic import atomic_dir, staging_dir, write_bytes_atomic


@pytest.fixture(params=[0o022, 0o077, 0o002])
def umask(request):
    previous = os.umask(request.param)
    yield request.param
    os.umask(previous)


def _mode(path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_atomic_files_and_folders_follow_the_umask(tmp_path, umask):
    file = tmp_path / "table.parquet"
    write_bytes_atomic(file, b"data")
    assert _mode(file) == 0o666 & ~umask
    with atomic_dir(tmp_path / "folder") as folder:
        (folder / "inside").write_bytes(b"x")
    assert _mode(tmp_path / "folder") == 0o777 & ~umask
    assert _mode(staging_dir(tmp_path, "release")) == 0o777 & ~umask
