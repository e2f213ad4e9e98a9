"""Helpers that damage a release copy the way a bug or a careless edit would."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.release.grasp_files import parquet_options
from graspdata.release.manifest import list_files, manifest_bytes

PART = "grasps/part-00000.parquet"


def load_manifest(root: Path) -> dict:
    return json.loads((root / "manifest.json").read_text())


def save_manifest(root: Path, manifest: dict, refresh_files: bool = True) -> None:
    """Write the manifest back; with ``refresh_files`` its hashes match the files again."""
    if refresh_files:
        manifest["files"] = list_files(root)
    (root / "manifest.json").write_bytes(manifest_bytes(manifest))


def object_row_group(root: Path, object_id: str, split: str = "train") -> int:
    """The row group of ``PART`` holding ``object_id``'s ``split`` grasps."""
    objects = pq.read_table(root / "objects.parquet").to_pylist()
    record = next(r for r in objects if r["object_id"] == object_id)
    assert record["grasps_file"] == PART
    return int(record[f"grasps_row_group_{split}"])


def rewrite_row_group(
    root: Path, group: int, change: Callable[[pa.Table], pa.Table], part: str = PART
) -> None:
    """Replace row group ``group`` of a part by ``change(it)``, keep the others, rehash.

    The hashes are refreshed so only the content problem remains for the checks to find.
    """
    path = root / part
    file = pq.ParquetFile(path)
    groups = [file.read_row_group(i) for i in range(file.metadata.num_row_groups)]
    groups[group] = change(groups[group])
    schema = groups[0].schema
    with pq.ParquetWriter(path, schema, **parquet_options(schema)) as writer:
        for table in groups:
            writer.write_table(table, row_group_size=max(table.num_rows, 1))
    save_manifest(root, load_manifest(root))


def replace_column(table: pa.Table, name: str, values: list) -> pa.Table:
    """``table`` with column ``name`` replaced by Python ``values`` (same type)."""
    index = table.column_names.index(name)
    column = pa.array(values, table.schema.field(name).type)
    return table.set_column(index, table.schema.field(name), column)
