"""Which hands exist and where their folders are, without loading any of them.

The shipped hands are folders of ``graspdata/hands``; a user's own hand folders are listed
in the environment variable ``GRASPDATA_HAND_PATH`` (folders separated by ``os.pathsep``,
as ``PATH``), each registered under the ``name`` of its ``hand.json``. Worker processes
inherit the variable; on a Ray cluster set it on every node (a worker without it says so:
``missing_in_worker_message``). This module reads only JSON, so the config can check a
hand's name when it is parsed (``graspdata.hands`` builds the ``HandSpec``).
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

HAND_PATH_VARIABLE = "GRASPDATA_HAND_PATH"
HAND_METADATA_FILE = "hand.json"
DEFAULT_HAND = "dlr_hit_2"
_HANDS_DIR = Path(__file__).resolve().parent / "hands"
SHIPPED_HANDS: dict[str, Path] = {
    "dlr_hit_2": _HANDS_DIR / "dlr_hit_2",
    "shadow": _HANDS_DIR / "shadow",
}


class HandFolderError(ValueError):
    """A hand folder that cannot be used: the message names the file and the field."""


def hand_folders() -> dict[str, Path]:
    """Name -> folder of every hand: the shipped ones, then ``GRASPDATA_HAND_PATH``'s.

    An entry without a readable ``hand.json`` is left out (``unknown_hand_message`` says
    why, for a name that is not found), so a stale entry does not stop the other hands.
    An entry that takes a registered hand's name is an error.
    """
    return _scan()[0]


def _scan() -> tuple[dict[str, Path], list[str]]:
    folders = dict(SHIPPED_HANDS)
    problems = []
    for entry in os.environ.get(HAND_PATH_VARIABLE, "").split(os.pathsep):
        if not entry.strip():
            continue
        folder = Path(entry).expanduser().resolve()
        try:
            name = _declared_name(folder)
        except HandFolderError as error:
            problems.append(str(error))
            continue
        if name in folders and folders[name] != folder:
            raise HandFolderError(
                f"{HAND_PATH_VARIABLE}: {folder} names its hand {name!r}, which is already "
                f"the hand in {folders[name]}; give it another name in its {HAND_METADATA_FILE}"
            )
        folders[name] = folder
    return folders, problems


def _declared_name(folder: Path) -> str:
    """The ``name`` of a listed folder's ``hand.json`` (read as plain JSON)."""
    path = folder / HAND_METADATA_FILE
    try:
        name = json.loads(path.read_bytes().removeprefix(b"\xef\xbb\xbf")).get("name")
    except (OSError, ValueError, AttributeError) as error:
        raise HandFolderError(
            f"{HAND_PATH_VARIABLE}: {path}: not a readable {HAND_METADATA_FILE} ({error})"
        ) from None
    if not isinstance(name, str) or not name:
        raise HandFolderError(f"{HAND_PATH_VARIABLE}: {path}: name: a non-empty string needed")
    return name


def available_hands() -> tuple[str, ...]:
    """Names accepted by ``graspdata.hands.get_hand``, sorted."""
    return tuple(sorted(hand_folders()))


def missing_in_worker_message(name: str) -> str:
    """What a worker says of a hand the run's driver found but it does not: whether
    ``GRASPDATA_HAND_PATH`` is unset here or lists no such hand, and how to give it one.

    A Ray worker has the environment of its node, not the driver's: a variable exported
    in the driver's shell is missing there unless the node had it or Ray passes it on.
    """
    value = os.environ.get(HAND_PATH_VARIABLE, "")
    if value.strip():
        missing = f"its {HAND_PATH_VARIABLE} is {value!r}, which lists no hand of that name"
    else:
        missing = f"{HAND_PATH_VARIABLE} is not set there"
    message = (
        f"hand {name!r}, which the run's driver found, is unknown in this worker (host "
        f"{socket.gethostname()}): {missing}. Set {HAND_PATH_VARIABLE} on every node to the "
        "hand's folder on a filesystem all nodes mount at the same path (export it before "
        f"`ray start`, or ray.init(runtime_env={{'env_vars': {{'{HAND_PATH_VARIABLE}': ...}}}}))"
    )
    return "; ".join([message, *_scan()[1]])


def unknown_hand_message(name: str) -> str:
    """What to say of a hand name that is not registered (and of unreadable path entries)."""
    folders, problems = _scan()
    message = (
        f"unknown hand {name!r}; available: {', '.join(sorted(folders))} (a hand folder "
        f"of your own: list it in {HAND_PATH_VARIABLE})"
    )
    return "; ".join([message, *problems])
