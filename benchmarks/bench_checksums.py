"""What verifying the checksums inside release files costs a reader (same process, A/B).

Parquet: the grasp part layout's sample columns (200,000 rows, row groups of 2,000,
float lists byte-stream-split, zstd, CRC32 page checksums) read 8 row groups per call
as the stream does, with ``page_checksum_verification`` off and on, interleaved.
Zarr: 300 clouds of 2048 points in chunks of 32, Blosc alone against Blosc + crc32c.
Medians of 9 passes each.

    python benchmarks/bench_checksums.py
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import zarr

from graspdata.release.integrity import PARQUET_WRITE, zarr_chunk_codecs

ROWS, ROW_GROUP, PASSES = 200_000, 2_000, 9


def _lists(rng: np.random.Generator, width: int) -> pa.Array:
    flat = pa.array(rng.random(ROWS * width, dtype=np.float32))
    return pa.FixedSizeListArray.from_arrays(flat, width).cast(pa.list_(pa.float32()))


def parquet_rates(folder: Path) -> dict[str, float]:
    rng = np.random.default_rng(0)
    columns = {"wrist_translation": 3, "wrist_quaternion_wxyz": 4, "joint_angles": 20}
    table = pa.table({name: _lists(rng, width) for name, width in columns.items()})
    table = table.append_column("success", pa.array(rng.random(ROWS) < 0.5))
    path = folder / "part.parquet"
    split = [f"{name}.list.element" for name in columns]
    pq.write_table(
        table, path, row_group_size=ROW_GROUP, use_byte_stream_split=split, use_dictionary=False,
        **PARQUET_WRITE,
    )  # fmt: skip

    def seconds(verify: bool) -> float:
        parquet = pq.ParquetFile(path, page_checksum_verification=verify)
        groups = parquet.metadata.num_row_groups
        start = time.perf_counter()
        for first in range(0, groups, 8):
            parquet.read_row_groups(list(range(first, min(first + 8, groups))))
        return time.perf_counter() - start

    times: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(PASSES):
        for verify in (False, True):
            times[verify].append(seconds(verify))
    plain, verified = (statistics.median(times[v]) for v in (False, True))
    return {
        "parquet_rows_per_s": round(ROWS / plain),
        "parquet_verified_rows_per_s": round(ROWS / verified),
        "parquet_verified_ratio": round(plain / verified, 3),
    }


def zarr_times(folder: Path) -> dict[str, float]:
    points = np.random.default_rng(1).random((300, 2048, 3), dtype=np.float32)
    codecs = {"blosc": zarr_chunk_codecs()[:1], "blosc_crc32c": zarr_chunk_codecs()}
    for name, compressors in codecs.items():
        array = zarr.create_array(
            folder / f"{name}.zarr", shape=points.shape, chunks=(32, 2048, 3),
            dtype="float32", compressors=compressors,
        )  # fmt: skip
        array[:] = points
    times: dict[str, list[float]] = {name: [] for name in codecs}
    for _ in range(PASSES):
        for name in codecs:
            array = zarr.open_array(folder / f"{name}.zarr", mode="r")
            start = time.perf_counter()
            array[:]
            times[name].append(time.perf_counter() - start)
    plain, checked = (statistics.median(times[name]) for name in codecs)
    return {
        "zarr_clouds_ms": round(plain * 1e3, 2),
        "zarr_clouds_crc32c_ms": round(checked * 1e3, 2),
        "zarr_crc32c_ratio": round(plain / checked, 3),
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as folder:
        print(json.dumps({**parquet_rates(Path(folder)), **zarr_times(Path(folder))}))


if __name__ == "__main__":
    main()
