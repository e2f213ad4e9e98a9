"""One experience's grasps of one split as flat numpy arrays, read with few copies.

The stream reads an object's row group once and gathers batches from these arrays
with index operations, so the per-sample cost is a few bytes of ``take``. Arrow gives
the list columns as one flat value buffer: a ``(n, 3)``, ``(n, 4)`` or ``(n, J)``
float32 array is a reshaped view of it, not a Python loop over rows. The grasp ids
of one object have one length (``{object_id}-{candidate:06d}``), so they are read as a
view of the string data buffer as fixed-width bytes and widened to unicode once per
experience, not once per batch.

The release writes each (object, split) as its own row group, so a split is read
without the others' bytes, and the row group's statistics (min = max = the split)
prove the split without decoding its column. A row group they do not vouch for is
read with its ``split`` column and filtered, so rows of another split are never
streamed as this one. Rows are selected by ``success`` when asked; a selection that
is one contiguous range (the normal case) stays a view.
A row without a settled grasp (only released failures can have one) has NaN pose and θ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.release.nulls import check_null_items

SAMPLE_COLUMNS = (
    "grasp_id",
    "split",
    "success",
    "wrist_translation",
    "wrist_quaternion_wxyz",
    "joint_angles",
)


@dataclass(frozen=True)
class GraspArrays:
    """Row ``i`` of every array is sample ``i``; arrays may be read-only views."""

    grasp_id: np.ndarray  # (n,) fixed-width unicode
    wrist_translation: np.ndarray  # (n, 3) float32, m, object frame
    wrist_quaternion_wxyz: np.ndarray  # (n, 4) float32, unit
    joint_angles: np.ndarray  # (n, J) float32, rad, manifest hand.joint_names order
    success: np.ndarray  # (n,) bool

    def __len__(self) -> int:
        return len(self.success)

    def take(self, rows: np.ndarray | slice) -> GraspArrays:
        """The selected rows (an index array copies, a slice stays a view)."""
        return GraspArrays(*(getattr(self, f.name)[rows] for f in fields(self)))

    @staticmethod
    def concatenate(parts: Sequence[GraspArrays]) -> GraspArrays:
        """Rows of ``parts`` one after the other (one copy)."""
        if len(parts) == 1:
            return parts[0]
        return GraspArrays(
            *(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(GraspArrays))
        )


def _single_chunk(column: pa.ChunkedArray) -> pa.Array:
    return column.chunk(0) if column.num_chunks == 1 else column.combine_chunks()


def _null_rows(array: pa.Array) -> np.ndarray | None:
    if not array.null_count:
        return None
    return array.is_null().to_numpy(zero_copy_only=False)


def fixed_width_floats(column: pa.ChunkedArray, width: int) -> np.ndarray:
    """A ``fixed_list<float32, width>`` column as ``(n, width)`` float32 (NaN for nulls)."""
    array = _single_chunk(column)
    values = array.values.slice(array.offset * width, len(array) * width)
    matrix = values.to_numpy(zero_copy_only=False).reshape(len(array), width)
    nulls = _null_rows(array)
    if nulls is not None:
        matrix = matrix.copy()
        matrix[nulls] = np.nan
    return matrix


def list_floats(column: pa.ChunkedArray, width: int, name: str) -> np.ndarray:
    """A ``list<float32>`` column whose non-null rows hold ``width`` values, as ``(n, width)``."""
    array = _single_chunk(column)
    n = len(array)
    offsets = array.offsets.to_numpy()
    lengths = np.diff(offsets)
    nulls = _null_rows(array)
    valid = np.ones(n, dtype=bool) if nulls is None else ~nulls
    if np.any(lengths[valid] != width):
        found = sorted(set(lengths[valid].tolist()) - {width})
        raise ValueError(f"{name}: rows of {found} values, the release's hand has {width}")
    values = array.values.to_numpy(zero_copy_only=False)
    if nulls is None and (n == 0 or offsets[-1] - offsets[0] == n * width):
        return values[offsets[0] : offsets[0] + n * width].reshape(n, width)
    matrix = np.full((n, width), np.nan, dtype=values.dtype)
    starts = offsets[:-1][valid]
    matrix[valid] = values[starts[:, None] + np.arange(width)]
    return matrix


def ascii_strings(column: pa.ChunkedArray) -> np.ndarray:
    """A string column of ASCII values as a fixed-width bytes array (a view when possible)."""
    array = _single_chunk(column)
    n = len(array)
    if n == 0:
        return np.empty(0, dtype="S1")
    if pa.types.is_string(array.type) and not array.null_count:
        buffers = array.buffers()
        offsets = np.frombuffer(buffers[1], dtype=np.int32)[array.offset : array.offset + n + 1]
        lengths = np.diff(offsets)
        width = int(lengths[0])
        if width > 0 and np.all(lengths == width):
            return np.frombuffer(buffers[2], dtype=f"S{width}", count=n, offset=int(offsets[0]))
    return np.array(array.to_pylist(), dtype="S")


def widen_ascii(values: np.ndarray) -> np.ndarray:
    """Fixed-width ASCII bytes as numpy unicode of the same width (~10x ``astype(str)``).

    A ``U`` character is the code point as a native uint32, so widening each byte is
    the conversion; ``astype(str)`` decodes string by string instead.
    """
    width = values.dtype.itemsize
    if values.dtype.kind != "S" or len(values) == 0:
        return values.astype(str)
    codes = np.ascontiguousarray(values).view(np.uint8).reshape(len(values), width)
    if codes.max() > 127:  # not ASCII (a file from elsewhere): decode as UTF-8
        return np.char.decode(values, "utf-8")
    return codes.astype(np.uint32).view(np.dtype(f"U{width}")).reshape(len(values))


def _selected_rows(table: pa.Table, split: str | None, only_successful: bool) -> np.ndarray | slice:
    """Rows of ``split`` (None: every row is of the split) and, if asked, successful."""
    mask = None if split is None else pc.equal(table.column("split"), split)
    if only_successful:
        success = table.column("success")
        mask = success if mask is None else pc.and_(mask, success)
    if mask is None:
        return slice(0, table.num_rows)
    rows = np.flatnonzero(mask.to_numpy(zero_copy_only=False))
    if len(rows) and rows[-1] - rows[0] + 1 == len(rows):
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


def w_nonnegative(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """q and -q are one rotation: every sample's comes with w >= 0, as the sampler writes
    them and the rotation augmentation returns them. A settled pose is MuJoCo's, whose
    sign is free (about 2 % of the quickstart's have w < 0 in the files)."""
    return np.where(quaternions_wxyz[:, :1] < 0, -quaternions_wxyz, quaternions_wxyz)


def grasp_arrays(
    table: pa.Table, split: str | None, only_successful: bool, n_joints: int
) -> GraspArrays:
    """The samples of ``split`` in a row-group table of ``SAMPLE_COLUMNS``.

    ``split`` None: the table holds only that split's rows (its ``split`` column may
    then be absent). A null item in a list column raises ``NullItemError``.
    """
    check_null_items(table)
    rows = _selected_rows(table, split, only_successful)
    return GraspArrays(
        grasp_id=widen_ascii(ascii_strings(table.column("grasp_id"))[rows]),
        wrist_translation=fixed_width_floats(table.column("wrist_translation"), 3)[rows],
        wrist_quaternion_wxyz=w_nonnegative(
            fixed_width_floats(table.column("wrist_quaternion_wxyz"), 4)[rows]
        ),
        joint_angles=list_floats(table.column("joint_angles"), n_joints, "joint_angles")[rows],
        success=table.column("success").to_numpy()[rows],
    )


def row_group_holds_only(parquet: pq.ParquetFile, row_group: int, column: str, value: str) -> bool:
    """Whether the row group's statistics prove every ``column`` value equals ``value``.

    False when they cannot tell (no statistics, nulls, or another value): then the
    caller reads the column and selects rows itself.
    """
    group = parquet.metadata.row_group(row_group)
    for index in range(group.num_columns):
        chunk = group.column(index)
        if chunk.path_in_schema != column:
            continue
        stats = chunk.statistics
        if stats is None or not stats.has_min_max or stats.null_count:
            return False
        return bool(stats.min == value and stats.max == value)
    return False


def read_split_row_groups(
    parquet: pq.ParquetFile,
    row_groups: Sequence[int | None],
    split: str,
    only_successful: bool,
    n_joints: int,
) -> list[GraspArrays]:
    """``read_grasp_arrays`` of several row groups of one file, in one Parquet call.

    One call lets pyarrow decode the row groups' columns in parallel; each row group
    must be vouched for by its statistics (else it is read on its own, filtered).
    """
    groups = [g for g in row_groups if g is not None]
    if len(groups) < 2 or not all(row_group_holds_only(parquet, g, "split", split) for g in groups):
        return [read_grasp_arrays(parquet, g, split, only_successful, n_joints) for g in row_groups]
    columns = [c for c in SAMPLE_COLUMNS if c != "split"]
    table = parquet.read_row_groups(groups, columns=columns)
    sizes = {g: parquet.metadata.row_group(g).num_rows for g in groups}
    out, offset = [], 0
    for group in row_groups:
        if group is None:
            out.append(read_grasp_arrays(parquet, None, split, only_successful, n_joints))
            continue
        part = table.slice(offset, sizes[group])
        out.append(grasp_arrays(part, None, only_successful, n_joints))
        offset += sizes[group]
    return out


def read_grasp_arrays(
    parquet: pq.ParquetFile,
    row_group: int | None,
    split: str,
    only_successful: bool,
    n_joints: int,
    use_threads: bool = True,
) -> GraspArrays:
    """Read the row group of one object's ``split`` (None: the split is empty).

    When the row group's statistics prove it holds only ``split`` (the release writer's
    files do), the ``split`` column is not decoded at all.
    """
    if row_group is None:
        table = parquet.schema_arrow.empty_table().select(list(SAMPLE_COLUMNS))
        return grasp_arrays(table, split, only_successful, n_joints)
    if row_group_holds_only(parquet, row_group, "split", split):
        columns = [c for c in SAMPLE_COLUMNS if c != "split"]
        table = parquet.read_row_group(row_group, columns=columns, use_threads=use_threads)
        return grasp_arrays(table, None, only_successful, n_joints)
    table = parquet.read_row_group(row_group, columns=list(SAMPLE_COLUMNS), use_threads=use_threads)
    return grasp_arrays(table, split, only_successful, n_joints)
