"""Atomic writes and content hashing.

Nothing half-written may ever look complete: every file and folder is built
under a temporary name in the same directory and moved into place with
``os.replace`` (atomic on POSIX for files; for folders the old copy is moved
aside first so a reader sees either the old or the new folder, never a mix).
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import logging
import os
import re
import shutil
import socket
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def sha256_bytes(data: bytes) -> str:
    """Hex sha256 of a byte string."""
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's content, read in chunks."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no whitespace: the form that is hashed."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def sha256_json(value: Any) -> str:
    """Hex sha256 of a value's canonical JSON."""
    return sha256_bytes(canonical_json(value).encode())


# Temporary files and folders this process is writing right now. A worker told to stop
# (SIGTERM, or its parent gone) removes them before it exits, so a stopped run leaves
# nothing half-written behind, not even under a temporary name.
_IN_PROGRESS: set[Path] = set()


def _umask() -> int:
    """This process's umask, read without changing it where Linux says it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore (a brief window for other threads)
    os.umask(mask)
    return mask


def _as_created(path: Path, mode: int) -> Path:
    """Give a ``mkstemp``/``mkdtemp`` path (0600/0700) the mode a plain create would get.

    Published releases and workdir tables must be readable by whom the umask allows
    (a shared ``/data/releases``), not only by their writer.
    """
    os.chmod(path, mode & ~_umask())
    return path


def remove_in_progress() -> None:
    """Remove every temporary file or folder this process has not finished writing."""
    for path in list(_IN_PROGRESS):
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        _IN_PROGRESS.discard(path)


@contextlib.contextmanager
def atomic_path(target: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success move it onto ``target``.

    On an exception the temporary file is removed and ``target`` is untouched.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = _as_created(Path(tmp_name), 0o666)
    _IN_PROGRESS.add(tmp)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        _IN_PROGRESS.discard(tmp)


def write_bytes_atomic(target: Path, data: bytes) -> None:
    """Write bytes to ``target`` atomically."""
    with atomic_path(target) as tmp:
        tmp.write_bytes(data)


def write_json_atomic(target: Path, value: Any) -> None:
    """Write pretty, key-sorted JSON atomically (stable bytes for hashing)."""
    text = json.dumps(value, indent=2, sort_keys=True, ensure_ascii=False) + "\n"
    write_bytes_atomic(target, text.encode())


@contextlib.contextmanager
def atomic_dir(target: Path) -> Iterator[Path]:
    """Yield an empty temporary folder beside ``target``; on success it replaces ``target``."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    _as_created(tmp, 0o777)
    _IN_PROGRESS.add(tmp)
    try:
        yield tmp
        replace_dir(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        _IN_PROGRESS.discard(tmp)


# ``atomic_path`` / ``atomic_dir`` names (.<target>.<8 random>.tmp) and ``replace_dir``'s
# trash folders (.<target>.<8 random>.old); a staging folder's name has its owner's
# host-pid and is ``remove_stale_staging``'s to judge.
_TEMPORARY = re.compile(r"^\.[^.].*\.[a-z0-9_]{8}\.tmp$")
_TRASH = re.compile(r"^\.[^.].*\.[a-z0-9_]{8}\.old$")
_STAGING = re.compile(r"^\..+\.[^.]+-\d+\.[a-z0-9_]{8}\.tmp$")


def remove_stale_temporaries(folders: Iterable[Path], keep_below: str) -> list[Path]:
    """Remove what this module's writers left in ``folders`` when their process was killed.

    Call it only while nothing else writes there: a run that holds its workdir's lock,
    before its first task, over that workdir's own stage folders. A ``SIGKILL`` or a
    power loss leaves a write in progress, which nothing would read or remove again.
    A subfolder holding a ``keep_below`` file (another workdir's lock, as an evaluation's
    output folder inside the workdir) is another run's and is left alone, as are staging
    folders (their owner may be alive) and anything not named as these writers name.
    """
    removed = []
    for root in folders:
        for folder, subfolders, files in os.walk(root):
            here = Path(folder)
            for name in files:
                if _TEMPORARY.match(name) and not _STAGING.match(name):
                    (here / name).unlink(missing_ok=True)
                    removed.append(here / name)
            kept = []
            for name in subfolders:
                path = here / name
                if path.is_symlink() or (path / keep_below).exists():
                    continue
                if (_TEMPORARY.match(name) and not _STAGING.match(name)) or _TRASH.match(name):
                    shutil.rmtree(path, ignore_errors=True)
                    removed.append(path)
                else:
                    kept.append(name)
            subfolders[:] = kept
    return removed


def replace_dir(source: Path, target: Path) -> None:
    """Move folder ``source`` onto ``target``, replacing any existing folder."""
    if target.exists():
        trash = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
        os.replace(target, trash / "old")
        os.replace(source, target)
        shutil.rmtree(trash, ignore_errors=True)
    else:
        os.replace(source, target)


def _owner() -> str:
    """``<host>-<pid>`` of this process, without dots (they separate the name's parts)."""
    return f"{socket.gethostname().replace('.', '_')}-{os.getpid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_staging(parent: Path, name: str | None = None) -> list[Path]:
    """Remove ``staging_dir`` folders for ``name`` (None: any name) left by dead processes
    of this host.

    A build killed mid-way (SIGKILL, power loss) cannot clean up after itself; the next
    build of the same name does, and a publish into a release's folder does for all its
    versions. Folders of live processes, of other hosts, or not made by ``staging_dir``
    are left alone.
    """
    host = _owner().rsplit("-", 1)[0]
    removed = []
    pattern = f".{glob.escape(name)}.*.tmp" if name is not None else ".*.tmp"
    for path in Path(parent).glob(pattern):
        # .<name>.<host>-<pid>.<random>.tmp: a name may hold dots (1.0.0), the rest not
        parts = path.name.removesuffix(".tmp").rsplit(".", 2)
        if len(parts) != 3 or (name is not None and parts[0] != f".{name}"):
            continue
        owner_host, _, pid = parts[1].rpartition("-")
        if owner_host != host or not pid.isdigit() or _alive(int(pid)):
            continue
        shutil.rmtree(path, ignore_errors=True)
        log.warning("removed %s, left by an interrupted build (process %s is gone)", path, pid)
        removed.append(path)
    return removed


def staging_dir(parent: Path, name: str) -> Path:
    """A new empty folder in ``parent`` to build ``name`` in before it is moved into place.

    Named ``.<name>.<host>-<pid>.<random>.tmp`` so that a later build can tell a dead
    build's leftovers (removed first) from a running one's.
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    remove_stale_staging(parent, name)
    folder = Path(tempfile.mkdtemp(prefix=f".{name}.{_owner()}.", suffix=".tmp", dir=parent))
    return _as_created(folder, 0o777)
