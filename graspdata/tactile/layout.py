"""Names and places of everything in a visual-tactile release folder, in one module.

The writer, the checks, the stream and the Tsinghua export import these names, so the
layout cannot differ between the code that writes a release and the code that reads it.
Shared names (manifest, meshes, hand, card, plots) come from the grasp release layout.
"""

from __future__ import annotations

# Re-exported (``X as X``) for the tactile writer, checks and readers.
from graspdata.release.layout import DATA_CARD as DATA_CARD
from graspdata.release.layout import HAND_DIR as HAND_DIR
from graspdata.release.layout import HULL_GLOB as HULL_GLOB
from graspdata.release.layout import MANIFEST as MANIFEST
from graspdata.release.layout import MESH_FILE as MESH_FILE
from graspdata.release.layout import MESHES_DIR as MESHES_DIR
from graspdata.release.layout import MJCF_FILE as MJCF_FILE
from graspdata.release.layout import PLOTS_DIR as PLOTS_DIR

# A manifest's ``kind``; ``graspdata check`` dispatches on it.
KIND = "visual-tactile"
# Bump the major version when a reader of the previous layout would misread a release.
# 1.1.0: Parquet page checksums and crc32c Zarr chunks (graspdata.release.integrity).
FORMAT_VERSION = "1.1.0"

TRIALS_TABLE = "trials.parquet"
TRIALS_ZARR = "trials.zarr"
PARAMS_FILE = "tactile_params.json"
TRIALS_SCHEMA = "tactile-trials"
MANIFEST_SCHEMA = "tactile-manifest"

SPLITS = ("train", "test")
VIEWS = ("front", "lateral")
PHASES = ("before", "during")  # seed 002's I_b and I_d

# trials.zarr arrays: dtype, the axes after the trial axis, and the unit.
ZARR_ARRAYS: dict[str, tuple[str, tuple[str, ...], str]] = {
    "tactile": ("float32", ("time", "taxel"), "N"),
    "joints": ("float32", ("time", "joint"), "rad"),
    "actuator_force": ("float32", ("time", "actuator"), "N·m"),
    "slip_m": ("float32", ("time",), "m"),
    "object_rise_m": ("float32", ("time",), "m"),
    "images": ("uint8", ("view", "phase", "height", "width", "rgb"), "sRGB"),
    "depth": ("uint16", ("view", "phase", "height", "width"), "mm (0: no return)"),
}
TIME_ARRAY = "time_s"
