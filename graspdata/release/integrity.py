"""Checksums inside every release data file, verified by every read.

The manifest's sha256 covers whole files, but checking it means reading the whole
release, so readers compare sizes by default. Without more, one flipped bit in a part
file or a Zarr chunk reached a trainer as a wrong value (a quaternion w of 2e38). So
Parquet pages carry the format's CRC32 page checksum and Zarr chunks a crc32c codec after
Blosc; readers verify both, and a damaged page or chunk fails the read that meets it.
Both are standard: pyarrow, duckdb and zarr-python read (and pyarrow and zarr verify)
them without this package.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq
from zarr.codecs import BloscCodec, Crc32cCodec

# Keyword arguments of pq.write_table / pq.ParquetWriter for a release's tables.
PARQUET_WRITE: dict[str, Any] = {"compression": "zstd", "write_page_checksum": True}
# ... and of pq.read_table / pq.ParquetFile: a page whose CRC differs raises OSError.
PARQUET_READ: dict[str, Any] = {"page_checksum_verification": True}


def zarr_chunk_codecs() -> tuple[BloscCodec, Crc32cCodec]:
    """The chunk codecs of every Zarr array a release writes: Blosc (zstd, byte shuffle),
    the fastest reading codec measured here, then a crc32c checksum of the result."""
    return (BloscCodec(cname="zstd", clevel=3, shuffle="shuffle"), Crc32cCodec())


def read_parquet(path: Path, **options: Any) -> pa.Table:
    """A whole release table, its page checksums verified."""
    return pq.read_table(path, **PARQUET_READ, **options)
