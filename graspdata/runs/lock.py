"""One run per workdir at a time: an advisory lock on ``WORKDIR/.graspdata.lock``.

Two runs on one workdir would race on the object table, merge each other's chunks and
publish from half-written inputs. ``flock`` is released by the kernel when the holding
process dies, so a run killed with SIGKILL never leaves a stale lock behind.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

LOCK_NAME = ".graspdata.lock"


class WorkdirBusyError(RuntimeError):
    """Another process is running a pipeline on the same workdir."""


@contextlib.contextmanager
def workdir_lock(workdir: Path) -> Iterator[None]:
    """Hold the workdir's lock for the duration of the block; fail at once if taken."""
    path = Path(workdir) / LOCK_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+", encoding="utf-8") as handle:
        if not _try_lock(handle):
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise WorkdirBusyError(f"{workdir}: in use by a running graspdata ({holder})") from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}\n")
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _try_lock(handle: Any) -> bool:
    """Take the exclusive lock; a second try after 50 ms rides out a status probe."""
    for attempt in range(2):
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if attempt == 0:
                time.sleep(0.05)
    return False


def lock_holder(workdir: Path) -> str | None:
    """Who holds the workdir's lock (``pid N``), or None when no run holds it now.

    Read-only, so a workdir one may not write still has a status; None when it cannot
    be told. The probe holds a shared lock for an instant; a run starting then retries.
    """
    path = Path(workdir) / LOCK_NAME
    try:
        with open(path, encoding="utf-8") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                return handle.read().strip() or "another process"
            fcntl.flock(handle, fcntl.LOCK_UN)
    except OSError:
        return None
    return None
