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


# Thrift compact protocol: a field header's low nibble 5 is an i32 (PageHeader fields 1-4).
_THRIFT_I32 = 5
# PageHeader field 4 is the optional CRC32 of the page; 1-3 (type and sizes) precede it.
_PAGE_HEADER_CRC_FIELD = 4
_PAGE_HEADER_PEEK = 64  # bytes: three i32 varints and the CRC fit in 21


def _varint(data: bytes, at: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[at]
        at += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if not byte & 0x80:
            return value, at


def _page_header_has_crc(data: bytes) -> bool | None:
    """Whether the Thrift-encoded Parquet page header starting ``data`` carries its CRC
    field; None when the bytes are not a page header's start."""
    at = field = 0
    try:
        while True:
            header = data[at]
            at += 1
            delta, kind = header >> 4, header & 0x0F
            if header == 0:  # the struct ends: no CRC
                return False
            if delta:
                field += delta
            else:
                zigzag, at = _varint(data, at)
                field = (zigzag >> 1) ^ -(zigzag & 1)
            if field == _PAGE_HEADER_CRC_FIELD:
                return True
            if field > _PAGE_HEADER_CRC_FIELD:
                return False
            if kind != _THRIFT_I32:
                return None
            _, at = _varint(data, at)
    except IndexError:
        return None


def parquet_columns_without_crc(path: Path) -> dict[str, list[int]]:
    """The columns of ``path`` with pages that carry no CRC32, each with the row groups
    where its first page has none (pyarrow's metadata says nothing of page checksums, so
    the first page header of every column chunk is read: a few bytes per column and row
    group). A writer sets checksums for all pages or none, but one file can hold row groups
    of two writers (appended to, or spliced from row groups of other files), so every row
    group is probed, not only the first."""
    metadata = pq.ParquetFile(path).metadata
    missing: dict[str, list[int]] = {}
    with path.open("rb") as file:
        for group_index in range(metadata.num_row_groups):
            group = metadata.row_group(group_index)
            if group.num_rows == 0:
                continue
            for index in range(group.num_columns):
                column = group.column(index)
                offset = column.data_page_offset
                if column.has_dictionary_page and column.dictionary_page_offset:
                    offset = min(offset, column.dictionary_page_offset)
                file.seek(offset)
                if not _page_header_has_crc(file.read(_PAGE_HEADER_PEEK)):
                    missing.setdefault(column.path_in_schema, []).append(group_index)
    return missing


def _codec_names(codecs: Any) -> set[str]:
    """Every codec's name in a Zarr v3 ``codecs`` list, sharding's inner codecs included."""
    names: set[str] = set()
    for codec in codecs if isinstance(codecs, list) else []:
        if isinstance(codec, dict):
            names.add(str(codec.get("name")))
            configuration = codec.get("configuration")
            if isinstance(configuration, dict):
                names |= _codec_names(configuration.get("codecs"))
    return names


def zarr_array_lacks_crc(metadata: Any) -> bool:
    """Whether a parsed Zarr v3 ``zarr.json`` is an array's without the crc32c codec."""
    if not isinstance(metadata, dict) or metadata.get("node_type") != "array":
        return False
    return Crc32cCodec().to_dict()["name"] not in _codec_names(metadata.get("codecs"))
