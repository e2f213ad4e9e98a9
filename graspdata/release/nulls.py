"""Null items inside list columns: refused by the reader, the stream and the checks.

pandas writes a NaN inside a list as null; a null item is a value nobody can train on.
A whole row may be null (a released failure without a settled grasp); an item may not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

__all__ = ["LIST_COLUMNS", "NullItemError", "check_null_items", "first_null_item", "part_null_item"]

LIST_COLUMNS = ("wrist_translation", "wrist_quaternion_wxyz", "joint_angles")


class NullItemError(ValueError):
    """A list column holds a null item: a value nobody can train on (NaN written by pandas)."""


def check_null_items(table: pa.Table) -> None:
    """Refuse a row group whose pose or θ lists hold a null item, naming grasp and column.

    The common case costs nothing: an Arrow child array without a validity bitmap
    counts no nulls, and chunks are inspected as they are (no copy). A row may be null
    as a whole (a released failure without a settled grasp streams as NaN); an item
    inside a list may not.
    """
    for name in LIST_COLUMNS:
        first_row = 0
        for chunk in table.column(name).chunks:
            if chunk.values.null_count:
                flat = pc.list_flatten(chunk)
                if flat.null_count:  # else the nulls lie outside this slice
                    nulls = np.flatnonzero(flat.is_null().to_numpy(zero_copy_only=False))
                    row = first_row + int(pc.list_parent_indices(chunk).to_numpy()[nulls[0]])
                    grasp_id = table.column("grasp_id")[row].as_py()
                    object_id = grasp_id.rsplit("-", 1)[0] if grasp_id else "?"
                    raise NullItemError(
                        f"object {object_id}, grasp {grasp_id}: {name} has a null item"
                    )
            first_row += len(chunk)


def first_null_item(column: pa.ChunkedArray) -> int | None:
    """The row of the first null item inside the list ``column``, or None."""
    array = column.combine_chunks()
    flat = pc.list_flatten(array)
    if not flat.null_count:
        return None
    first = np.flatnonzero(flat.is_null().to_numpy(zero_copy_only=False))[0]
    return int(pc.list_parent_indices(array).to_numpy()[first])


def part_null_item(path: Path) -> str | None:
    """Why a grasp part holds a null list item, or None.

    A row group is read only where its column statistics count nulls (a released
    failure's null pose is counted too): a release of successes costs the footers alone.
    """
    parquet = pq.ParquetFile(path)
    for group in range(parquet.metadata.num_row_groups):
        if not _counts_nulls(parquet.metadata.row_group(group)):
            continue
        try:
            check_null_items(parquet.read_row_group(group, columns=["grasp_id", *LIST_COLUMNS]))
        except NullItemError as error:
            return str(error)
    return None


def _counts_nulls(group: pq.RowGroupMetaData) -> bool:
    """Whether a row group's statistics count a null in a list column (or cannot tell)."""
    for index in range(group.num_columns):
        chunk = group.column(index)
        if chunk.path_in_schema.split(".", 1)[0] in LIST_COLUMNS:
            stats = chunk.statistics
            if stats is None or not stats.has_null_count or stats.null_count:
                return True
    return False
