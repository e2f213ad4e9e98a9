"""The object table ``WORKDIR/objects/objects.parquet``: one row per object."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import atomic_path
from graspdata.schemas import arrow_schema
from graspdata.stage import StageInputError
from graspdata.workdir import objects_dir

TABLE_NAME = "objects.parquet"
SCHEMA_NAME = "objects"


def table_path(workdir: Path) -> Path:
    """Path of the object table inside a workdir."""
    return objects_dir(workdir) / TABLE_NAME


def records_to_table(records: list[dict[str, Any]]) -> pa.Table:
    """Rows -> Arrow table with the published schema (fails on a drifting row)."""
    return pa.Table.from_pylist(records, schema=arrow_schema(SCHEMA_NAME))


def write_table(workdir: Path, records: list[dict[str, Any]]) -> Path:
    """Write the object table atomically; returns its path."""
    target = table_path(workdir)
    with atomic_path(target) as tmp:
        pq.write_table(records_to_table(records), tmp, compression="zstd")
    return target


def require_object_table(workdir: Path, stage: str) -> None:
    """Refuse to run ``stage`` on a workdir without an object table: it would do nothing
    and call that done (a config that leaves the objects stage out of a fresh workdir)."""
    if not table_path(workdir).is_file():
        raise StageInputError(
            f"{workdir}: no object table ({table_path(workdir)}); run the objects stage "
            f"before {stage}"
        )


def read_records(workdir: Path) -> list[dict[str, Any]]:
    """All rows of the object table, or an empty list when there is none yet."""
    path = table_path(workdir)
    if not path.is_file():
        return []
    return pq.read_table(path).to_pylist()
