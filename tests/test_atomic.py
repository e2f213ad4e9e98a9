"""Atomic writes give files and folders the modes a plain create would (the umask's)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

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


def test_a_killed_writers_temporaries_are_found_and_removed(tmp_path):
    """What SIGKILL leaves of atomic_path/atomic_dir is removed; nothing else is."""
    import multiprocessing
    import os

    from graspdata.atomic import atomic_dir, atomic_path, remove_stale_temporaries

    def killed_mid_write(root: str) -> None:
        with atomic_path(Path(root) / "trials" / "a.parquet") as tmp:
            tmp.write_bytes(b"half")
            with atomic_dir(Path(root) / "objects" / "mug") as folder:
                (folder / "mesh.obj").write_text("v 0 0 0\n")
                os._exit(9)  # no cleanup runs, as under SIGKILL

    process = multiprocessing.get_context("fork").Process(
        target=killed_mid_write, args=(str(tmp_path),)
    )
    process.start()
    process.join()
    assert process.exitcode == 9
    (tmp_path / "objects" / "kept.obj").write_text("mine")
    (tmp_path / ".graspdata.lock").write_text("")
    left = sorted(p.relative_to(tmp_path).parts[0] for p in remove_stale_temporaries(tmp_path))
    assert left == ["objects", "trials"]
    remaining = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert remaining == [".graspdata.lock", "objects", "objects/kept.obj", "trials"]
