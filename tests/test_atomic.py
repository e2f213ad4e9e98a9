"""Atomic writes give files and folders the modes a plain create would (the umask's)."""

from __future__ import annotations

import multiprocessing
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
    """What SIGKILL leaves of atomic_path/atomic_dir is removed; nothing else is: not a
    nested workdir's (another run's lock), not a staging folder, not a user's file."""
    from graspdata.atomic import atomic_dir, atomic_path, remove_stale_temporaries, staging_dir

    def killed_mid_write(root: str) -> None:
        with atomic_path(Path(root) / "trials" / "a.parquet") as tmp:
            tmp.write_bytes(b"half")
            with atomic_dir(Path(root) / "objects" / "mug") as folder:
                (folder / "mesh.obj").write_text("v 0 0 0\n")
                os._exit(9)  # no cleanup runs, as under SIGKILL

    context = multiprocessing.get_context("fork")
    process = context.Process(target=killed_mid_write, args=(str(tmp_path),))
    process.start()
    process.join()
    assert process.exitcode == 9
    (tmp_path / "objects" / "kept.obj").write_text("mine")
    (tmp_path / "objects" / ".notes.20240101.old").write_text("a user's")
    nested = tmp_path / "objects" / "eval"  # an evaluation writing into its own workdir
    nested.mkdir()
    (nested / ".graspdata.lock").write_text("")
    with atomic_path(nested / "summary.json") as live:
        live.write_text("{}")
        staging = staging_dir(tmp_path / "trials", "1.0.0")  # a live publisher's
        folders = [tmp_path / "objects", tmp_path / "trials"]
        removed = remove_stale_temporaries(folders, ".graspdata.lock")
        assert live.exists() and staging.is_dir()
    left = sorted(p.relative_to(tmp_path).parts[0] for p in removed)
    assert left == ["objects", "trials"]
    assert (tmp_path / "objects" / ".notes.20240101.old").exists()
    assert (
        not list((tmp_path / "objects").glob(".mug.*"))
        and (tmp_path / "objects" / "kept.obj").exists()
    )
