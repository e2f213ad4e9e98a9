"""HDF5 export and import in the style of ACRONYM (one file per object).

Tools written for ACRONYM read ``grasps/transforms`` (N, 4, 4) and
``grasps/qualities/flex/object_in_gripper``; the export writes those keys (the values
come from MuJoCo, not FleX; the key names are kept so the tools work unchanged), the
``object/*`` keys, ``gripper/type`` and, for a multi-fingered hand,
``gripper/configuration`` (N, n_joints) with ``gripper/joint_names``.

ACRONYM has no place for the other grasp columns, so every column is also stored
losslessly under ``graspdata/columns/<name>`` (null rows listed in
``graspdata/null_masks/<name>``). ``import_hdf5`` rebuilds the release grasp table from
those and refuses a file whose ACRONYM view disagrees with them.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from graspdata.atomic import atomic_path
from graspdata.release import layout
from graspdata.release.reader import Experience, Release, ReleaseFormatError, open_release
from graspdata.rotations import quaternion_matrices
from graspdata.schemas import arrow_schema

QUALITIES = "grasps/qualities/flex"
DRIFT_KEYS = {
    "object_motion_during_closing_linear": "object_drift_close_m",
    "object_motion_during_closing_angular": "object_drift_close_rad",
    "object_motion_during_shaking_linear": "object_drift_shake_m",
    "object_motion_during_shaking_angular": "object_drift_shake_rad",
}
COLUMNS_GROUP = "graspdata/columns"
MASKS_GROUP = "graspdata/null_masks"
_STRING = h5py.string_dtype("utf-8")


class InteropError(ValueError):
    """A file that cannot be exported or imported; the message names it."""


def _fixed_matrix(column: pa.ChunkedArray | pa.Array, width: int, fill: float) -> np.ndarray:
    """(N, width) values of a list column; null rows filled with ``fill``."""
    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    valid = np.asarray(pc.is_valid(array).to_numpy(zero_copy_only=False), dtype=bool)
    out = np.full((len(array), width), fill, dtype=np.float64)
    if valid.any():
        values = pc.list_flatten(array.filter(pa.array(valid))).to_numpy(zero_copy_only=False)
        out[valid] = values.reshape(-1, width)
    return out


def _success(grasps: pa.Table) -> np.ndarray:
    return np.asarray(grasps.column("success").to_numpy(), dtype=np.int64)


def transforms(grasps: pa.Table) -> np.ndarray:
    """Homogeneous wrist poses (N, 4, 4) in the object frame; NaN where not settled."""
    translation = _fixed_matrix(grasps.column("wrist_translation"), 3, np.nan)
    rotation = quaternion_matrices(_fixed_matrix(grasps.column("wrist_quaternion_wxyz"), 4, np.nan))
    out = np.zeros((grasps.num_rows, 4, 4))
    out[:, :3, :3] = rotation
    out[:, :3, 3] = translation
    out[:, 3, 3] = 1.0
    return out


def _list_width(array: pa.Array, name: str) -> int:
    lengths = pc.list_value_length(array).drop_null()
    widths = pc.unique(lengths).to_pylist()
    if len(widths) > 1:
        raise InteropError(f"column {name!r} has lists of lengths {widths}; HDF5 needs one")
    return int(widths[0]) if widths else 0


def _write_column(file: h5py.File, name: str, column: pa.ChunkedArray) -> None:
    """One grasp column as an HDF5 dataset (+ null mask when it has nulls)."""
    array = column.combine_chunks()
    data_type = array.type
    nulls = np.asarray(pc.is_null(array).to_numpy(zero_copy_only=False), dtype=bool)
    if pa.types.is_list(data_type) or pa.types.is_fixed_size_list(data_type):
        width = _list_width(array, name)
        is_float = pa.types.is_floating(data_type.value_type)
        values = _fixed_matrix(array, width, np.nan if is_float else 0)
        dtype = data_type.value_type.to_pandas_dtype()
        file.create_dataset(f"{COLUMNS_GROUP}/{name}", data=values.astype(dtype))
    elif pa.types.is_string(data_type):
        values = pc.fill_null(array, "").to_pylist()
        file.create_dataset(f"{COLUMNS_GROUP}/{name}", data=values, dtype=_STRING)
    else:
        filled = pc.fill_null(array, False if pa.types.is_boolean(data_type) else 0)
        file.create_dataset(f"{COLUMNS_GROUP}/{name}", data=filled.to_numpy(zero_copy_only=False))
    if nulls.any():
        file.create_dataset(f"{MASKS_GROUP}/{name}", data=nulls)


def _inertia(mjcf: Path) -> np.ndarray:
    """The 3x3 inertia tensor (kg m², about the centre of mass) from an object MJCF."""
    inertial = ET.parse(mjcf).getroot().find(".//inertial")
    if inertial is None or inertial.get("fullinertia") is None:
        raise InteropError(f"{mjcf}: no <inertial fullinertia=...>")
    xx, yy, zz, xy, xz, yz = (float(v) for v in inertial.get("fullinertia", "").split())
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _write_object_file(
    path: Path, release: Release, experience: Experience, record: dict[str, Any]
) -> None:
    grasps = experience.read_grasps()
    inertia = _inertia(experience.mesh_dir / layout.MJCF_FILE)
    manifest, hand = release.manifest, release.manifest.hand
    with atomic_path(path) as tmp, h5py.File(tmp, "w", track_order=True) as file:
        file["grasps/transforms"] = transforms(grasps)
        file[f"{QUALITIES}/object_in_gripper"] = _success(grasps)
        for key, column in DRIFT_KEYS.items():
            values = grasps.column(column).to_numpy(zero_copy_only=False).astype(np.float64)
            file[f"{QUALITIES}/{key}"] = values
        file["gripper/type"] = np.bytes_(hand.name)
        file["gripper/configuration"] = _fixed_matrix(
            grasps.column("joint_angles"), len(hand.joint_names), np.nan
        )
        file["gripper/joint_names"] = np.array([n.encode() for n in hand.joint_names])
        object_id = experience.object_id
        mesh = experience.mesh_dir.relative_to(release.root) / layout.MESH_FILE
        file["object/file"] = np.bytes_(mesh.as_posix())
        file["object/scale"] = 1.0
        file["object/mass"] = float(record["mass_kg"])
        file["object/density"] = float(record["density_kg_m3"])
        file["object/volume"] = float(record["volume_m3"])
        file["object/com"] = np.zeros(3)
        file["object/inertia"] = inertia
        for name in grasps.column_names:
            _write_column(file, name, grasps.column(name))
        attributes = {
            "object_id": object_id,
            "experience_index": experience.index,
            "release_name": manifest.name,
            "release_version": manifest.version,
            "release_manifest_sha256": release.content_sha256,
            "hand_root_body": hand.root_body,
            "simulator": "mujoco " + ", ".join(manifest.simulation.mujoco_versions),
            "columns": json.dumps(grasps.column_names),
        }
        file["graspdata"].attrs.update(attributes)


def export_hdf5(release: Path, out_dir: Path) -> list[Path]:
    """Write ``<object_id>.h5`` for every kept object of ``release`` into ``out_dir``."""
    try:
        opened = open_release(release)
    except ReleaseFormatError as error:
        raise InteropError(str(error)) from None
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = opened.object_rows()
    written = []
    for experience in opened.experiences():
        path = out_dir / f"{experience.object_id}.h5"
        _write_object_file(path, opened, experience, records[experience.object_id])
        written.append(path)
    return written


def _read_column(file: h5py.File, name: str, field: pa.Field, path: Path) -> pa.Array:
    try:
        values = file[f"{COLUMNS_GROUP}/{name}"][()]
    except KeyError:
        raise InteropError(
            f"{path}: no {COLUMNS_GROUP}/{name} (not written by graspdata?)"
        ) from None
    mask_key = f"{MASKS_GROUP}/{name}"
    mask = np.asarray(file[mask_key][()], dtype=bool) if mask_key in file else None
    data_type = field.type
    if pa.types.is_list(data_type) or pa.types.is_fixed_size_list(data_type):
        values = np.asarray(values)
        width = values.shape[1] if values.ndim == 2 else 0
        flat = pa.array(values.reshape(-1).astype(data_type.value_type.to_pandas_dtype()))
        arrow_mask = None if mask is None else pa.array(mask)
        if pa.types.is_fixed_size_list(data_type):
            return pa.FixedSizeListArray.from_arrays(flat, width, mask=arrow_mask)
        offsets = pa.array(np.arange(len(values) + 1, dtype=np.int32) * width)
        return pa.ListArray.from_arrays(offsets, flat, mask=arrow_mask).cast(data_type)
    if pa.types.is_string(data_type):
        strings = [v.decode() if isinstance(v, bytes) else str(v) for v in values]
        return pa.array(strings, pa.string(), mask=mask)
    return pa.array(np.asarray(values), data_type, mask=mask)


def _check_acronym_view(file: h5py.File, table: pa.Table, path: Path) -> None:
    """The ACRONYM keys must say what the lossless columns say."""
    success = file[f"{QUALITIES}/object_in_gripper"][()]
    if not np.array_equal(success, _success(table)):
        raise InteropError(f"{path}: {QUALITIES}/object_in_gripper disagrees with success")
    stored = file["grasps/transforms"][()]
    expected = transforms(table)
    if stored.shape != expected.shape or not np.allclose(
        stored, expected, atol=1e-5, equal_nan=True
    ):
        raise InteropError(f"{path}: grasps/transforms disagrees with the wrist pose columns")


def import_hdf5(paths: Sequence[Path]) -> pa.Table:
    """The release grasp table of exported files (in experience order when recorded)."""
    schema = arrow_schema(layout.GRASPS_SCHEMA)
    tables: list[tuple[tuple[int, str], pa.Table]] = []
    for path in paths:
        path = Path(path)
        try:
            file = h5py.File(path, "r")
        except OSError as error:
            raise InteropError(f"{path}: not an HDF5 file ({error})") from None
        with file:
            columns = [_read_column(file, f.name, f, path) for f in schema]
            table = pa.Table.from_arrays(columns, schema=schema)
            _check_acronym_view(file, table, path)
            index = file["graspdata"].attrs.get("experience_index", -1)
        tables.append(((int(index), path.name), table))
    if not tables:
        raise InteropError("no HDF5 files to import")
    return pa.concat_tables([t for _, t in sorted(tables, key=lambda item: item[0])])
