"""Names and places of everything in a release folder, in one module.

Writers, checks, export and diff all import these names, so the layout cannot
differ between the code that writes a release and the code that verifies it.
"""

from __future__ import annotations

from pathlib import Path

# Every release kind's manifest names its kind and format version the same way.
# Bump the major version when a reader of the previous layout would misread a release.
# 2.0.0: one row group per (object, split) instead of one per object.
# 3.0.0: the manifest names its kind ("kind": "grasps"); the files are unchanged.
# 3.1.0: objects.parquet gains hull_gap_m; the label audit gains its hold test. A reader
# of 3.0 files reads them (a 3.0 checker, which wants the exact columns, does not).
# 3.2.0: Parquet pages carry CRC32 page checksums and Zarr chunks a crc32c codec
# (graspdata.release.integrity); readers of 3.1 read them, and read 3.1 files.
KIND = "grasps"
FORMAT_VERSION = "3.2.0"

# Where releases and data card copies go unless told: folders of the current directory.
DEFAULT_RELEASES_DIR = Path("releases")
DEFAULT_DATA_CARDS_DIR = Path("data_cards")

MANIFEST = "manifest.json"
OBJECTS_TABLE = "objects.parquet"
GRASPS_DIR = "grasps"
CLOUDS = "clouds.zarr"
MESHES_DIR = "meshes"
HAND_DIR = "hand"
DATA_CARD = "data_card.md"
PLOTS_DIR = "plots"
TRIAL_PARAMS = "trial_params.json"

# Files copied from ``WORKDIR/objects/<object_id>/`` into ``meshes/<object_id>/``.
MESH_FILE = "mesh.obj"
MJCF_FILE = "object.xml"
HULL_GLOB = "hull_*.stl"

SPLITS = ("train", "val", "test")

# objects.parquet: the row group of grasps_file holding one split of an object (null: empty).
ROW_GROUP_COLUMNS = {split: f"grasps_row_group_{split}" for split in SPLITS}

GRASPS_SCHEMA = "grasps"
OBJECTS_SCHEMA = "release-objects"
MANIFEST_SCHEMA = "manifest"

# clouds.zarr members
CLOUD_POINTS = "points"
CLOUD_NORMALS = "normals"
CLOUD_OBJECT_ROW = "object_row"
CLOUD_ARRAYS = (CLOUD_POINTS, CLOUD_NORMALS, CLOUD_OBJECT_ROW)  # and nothing else
CLOUD_ZARR_FORMAT = 3


def grasp_part_name(index: int) -> str:
    """Release-relative path of grasp part file ``index``."""
    return f"{GRASPS_DIR}/part-{index:05d}.parquet"


def unpublished_detail(releases_dir: Path, name: str, version: str) -> str | None:
    """For ``graspdata status``: why a stage whose work is done is not, or None when its
    release ``RELEASES/<name>/<version>`` is published."""
    target = release_dir(releases_dir, name, version)
    return None if (target / MANIFEST).is_file() else f"{target} not published"


def release_dir(releases_dir: Path, name: str, version: str) -> Path:
    """``RELEASES/<name>/<version>``."""
    return Path(releases_dir) / name / version


def data_card_copy_path(data_cards_dir: Path, name: str) -> Path:
    """``data_cards/<name>.md``: the card of a release name's latest published version."""
    return Path(data_cards_dir) / f"{name}.md"


def object_row_groups(record: dict) -> list[int]:
    """Row groups of an objects.parquet record's grasps, in split order (train, val, test).

    Reading them all with ``ParquetFile.read_row_groups`` gives the object's grasps.
    """
    groups = (record.get(column) for column in ROW_GROUP_COLUMNS.values())
    return [int(group) for group in groups if group is not None]
