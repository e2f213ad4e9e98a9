"""The grasp part files ``grasps/part-*.parquet``: one row group per object and split.

Encoding choices follow the measurements in ``toolchain-measurements.md`` §7 (zstd, no
dictionary, byte-stream-split is the fastest to write and read float columns):

- float columns (also inside lists) use BYTE_STREAM_SPLIT and no dictionary;
- low-cardinality string columns (object_id, split, failure_reason, ...) use a
  dictionary, the unique ``grasp_id`` does not;
- each object's grasps of one split are one row group (train, val, test, one after
  the other; an empty split has none), so a trainer streaming the train split reads
  exactly its rows, nothing of val and test, with one row-group read per experience;
  row-group statistics let filters on ``object_id`` or ``split`` skip the rest. A part
  file is closed before it would exceed ``max_rows_per_file``; an object never spans
  two files.

Parquet output of pyarrow is a pure function of the data and these options (the footer's
``created_by`` names the pyarrow version, which the manifest records too), so the same
grasps give byte-identical files.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.release.integrity import PARQUET_WRITE
from graspdata.release.layout import SPLITS, grasp_part_name

# Unique per row: a dictionary would only grow the file.
_NO_DICTIONARY_STRINGS = frozenset({"grasp_id"})


def _leaf_type(data_type: pa.DataType) -> tuple[pa.DataType, bool]:
    """The value type of a column and whether it is nested in a list."""
    if pa.types.is_list(data_type) or pa.types.is_fixed_size_list(data_type):
        return data_type.value_type, True
    return data_type, False


def parquet_options(schema: pa.Schema) -> dict[str, Any]:
    """``pq.ParquetWriter`` keyword arguments for a grasp table of ``schema``."""
    byte_stream_split = []
    dictionary = []
    for field in schema:
        leaf, nested = _leaf_type(field.type)
        if pa.types.is_floating(leaf):
            byte_stream_split.append(f"{field.name}.list.element" if nested else field.name)
        elif pa.types.is_string(leaf) and field.name not in _NO_DICTIONARY_STRINGS:
            dictionary.append(field.name)
    return {
        **PARQUET_WRITE,
        "use_dictionary": dictionary,
        "use_byte_stream_split": byte_stream_split,
        "write_statistics": True,
    }


class GraspPartWriter:
    """Append objects' grasp tables to part files under a release root, in order."""

    def __init__(self, root: Path, schema: pa.Schema, max_rows_per_file: int) -> None:
        self.root = Path(root)
        self.schema = schema
        self.max_rows_per_file = max_rows_per_file
        self.parts: list[str] = []
        self._writer: pq.ParquetWriter | None = None
        self._rows_in_part = 0
        self._groups_in_part = 0

    def write_object(self, table: pa.Table) -> tuple[str, dict[str, int | None]]:
        """Write one object's grasps, sorted by split, as a row group per non-empty split.

        Returns the part's relpath and the row group of each split (None when empty).
        """
        if table.schema != self.schema:
            raise ValueError("grasp table does not have the release grasp schema")
        full = self._rows_in_part + table.num_rows > self.max_rows_per_file
        if self._writer is None or (full and self._rows_in_part > 0):
            self._open_next_part()
        assert self._writer is not None
        groups: dict[str, int | None] = {}
        for split, (start, stop) in split_ranges(table).items():
            if start == stop:
                groups[split] = None
                continue
            self._writer.write_table(table.slice(start, stop - start), row_group_size=stop - start)
            groups[split] = self._groups_in_part
            self._groups_in_part += 1
        self._rows_in_part += table.num_rows
        return self.parts[-1], groups

    def _open_next_part(self) -> None:
        self.close()
        relpath = grasp_part_name(len(self.parts))
        path = self.root / relpath
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = pq.ParquetWriter(path, self.schema, **parquet_options(self.schema))
        self.parts.append(relpath)
        self._rows_in_part = 0
        self._groups_in_part = 0

    def close(self) -> None:
        """Finish the open part file (idempotent)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def split_ranges(table: pa.Table) -> dict[str, tuple[int, int]]:
    """Row range ``[start, stop)`` of each split in a table sorted by split."""
    codes = np.full(table.num_rows, len(SPLITS), dtype=np.int64)
    names = table.column("split").to_numpy(zero_copy_only=False)
    for code, split in enumerate(SPLITS):
        codes[names == split] = code
    if np.any(codes == len(SPLITS)) or np.any(np.diff(codes) < 0):
        raise ValueError("grasp rows must be sorted by split (train, val, test)")
    bounds = np.searchsorted(codes, np.arange(len(SPLITS) + 1))
    return {split: (int(bounds[i]), int(bounds[i + 1])) for i, split in enumerate(SPLITS)}


def write_grasp_table(path: Path, table: pa.Table) -> None:
    """Write a whole grasp table to one file with the release encodings."""
    pq.write_table(table, path, **parquet_options(table.schema))
