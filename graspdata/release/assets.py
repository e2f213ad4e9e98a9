"""Files every kind of release ships so its trials can be re-simulated.

The object folders' meshes, hulls and MJCF go to ``meshes/<object_id>/``, the hand model
folder to ``hand/``.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

from graspdata.hands.spec import (
    HAND_FILES_RULE,
    HandSpec,
    folder_files,
    hand_loaded_files,
    shipped_hand_file,
)
from graspdata.release import layout
from graspdata.release.publish import ReleaseError

log = logging.getLogger(__name__)


class MissingAssetError(ReleaseError):
    """An object folder lacks a file a release must ship; the message names it."""


def copy_object_files(source_dir: Path, target_dir: Path) -> list[Path]:
    """Copy ``mesh.obj``, ``object.xml`` and ``hull_*.stl`` of an object folder."""
    source_dir, target_dir = Path(source_dir), Path(target_dir)
    files = [source_dir / layout.MESH_FILE, source_dir / layout.MJCF_FILE]
    files += sorted(source_dir.glob(layout.HULL_GLOB))
    target_dir.mkdir(parents=True, exist_ok=True)
    copied = []
    for path in files:
        if not path.is_file():
            raise MissingAssetError(f"{path}: missing (object folder incomplete; rerun objects)")
        shutil.copyfile(path, target_dir / path.name)
        copied.append(target_dir / path.name)
    return copied


def copy_hand_files(hand: HandSpec, target_dir: Path) -> str:
    """Copy the hand folder (no Python, no hidden files); return the MJCF's path in it.

    The whole folder of ``hand.json``, so an MJCF in a subfolder travels with the JSON
    files beside it: the MJCF and every file it loads, and the files of the types a
    release's hand folder holds (``graspdata.hands.spec.shipped_hand_file``, which
    ``graspdata check`` holds the release to). Any other file (a ``.dae`` the model does
    not load, a script) is left out with a warning: nothing loads it, and the check would
    refuse the release.
    """
    source = hand.folder or hand.mjcf_path.parent
    loaded = hand_loaded_files(source, hand.mjcf_path)
    left_out = []
    for path in folder_files(source):
        relative = path.relative_to(source)
        if not shipped_hand_file(relative.as_posix(), loaded):
            left_out.append(relative.as_posix())
            continue
        target = Path(target_dir) / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    if left_out:
        shown = ", ".join(left_out[:5]) + (" …" if len(left_out) > 5 else "")
        log.warning("%s: not copied into the release (%s): %s", source, HAND_FILES_RULE, shown)
    return hand.mjcf_path.relative_to(source).as_posix()
