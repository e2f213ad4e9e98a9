"""Files every kind of release ships so its trials can be re-simulated.

The object folders' meshes, hulls and MJCF go to ``meshes/<object_id>/``, the hand model
folder to ``hand/``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from graspdata.hands.spec import HandSpec, folder_files
from graspdata.release import layout
from graspdata.release.publish import ReleaseError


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
    files beside it.
    """
    source = hand.folder or hand.mjcf_path.parent
    for path in folder_files(source):
        target = Path(target_dir) / path.relative_to(source)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    return hand.mjcf_path.relative_to(source).as_posix()
