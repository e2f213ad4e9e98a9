"""``clouds.zarr``: every kept object's complete surface point cloud and normals (Zarr v3).

Arrays ``points`` and ``normals`` are float32 ``(n_kept, N, 3)`` (metres, object frame;
unit outward normals) in chunks of ``CLOUD_CHUNK_OBJECTS`` consecutive experiences: a
stream walks experiences in order and reads a chunk per 32 of them (one chunk per
object made the per-file overhead of Zarr ten times the cost of the data), while one
experience's cloud is still a single ~1 ms chunk read. Row ``i`` is experience ``i``;
``object_row[i]`` is the object's row in ``objects.parquet`` and the root attribute
``object_ids`` names it. Chunks are Blosc (zstd, byte shuffle), the fastest reading
codec measured here, then a crc32c checksum (``graspdata.release.integrity``). Zarr
writes no timestamps, so the same clouds give the same bytes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import zarr

from graspdata.release.integrity import zarr_chunk_codecs
from graspdata.release.layout import (
    CLOUD_NORMALS,
    CLOUD_OBJECT_ROW,
    CLOUD_POINTS,
    CLOUD_ZARR_FORMAT,
    OBJECTS_TABLE,
)

# Experiences per chunk of points and normals (the stream's read window).
CLOUD_CHUNK_OBJECTS = 32


def cloud_chunk_shape(n_objects: int, n_points: int) -> tuple[int, int, int]:
    """Chunk shape of ``points`` and ``normals`` for ``n_objects`` clouds of ``n_points``."""
    return (min(CLOUD_CHUNK_OBJECTS, max(n_objects, 1)), n_points, 3)


def write_clouds(
    path: Path,
    object_ids: Sequence[str],
    object_rows: Sequence[int],
    clouds: Sequence[tuple[np.ndarray, np.ndarray]],
) -> int:
    """Write the clouds (points, normals per object, experience order); returns N."""
    if not clouds:
        raise ValueError("no clouds to write")
    n_points = clouds[0][0].shape[0]
    for object_id, (points, normals) in zip(object_ids, clouds, strict=True):
        if points.shape != (n_points, 3) or normals.shape != (n_points, 3):
            raise ValueError(
                f"{object_id}: cloud has shape {points.shape}/{normals.shape}, the release "
                f"needs ({n_points}, 3) for every object (same objects.processing.point_count)"
            )
    root = zarr.open_group(Path(path), mode="w-", zarr_format=CLOUD_ZARR_FORMAT)
    root.attrs.update(
        {
            "description": "complete surface point clouds of the kept objects, experience order",
            "object_ids": list(object_ids),
            "objects_table": OBJECTS_TABLE,
        }
    )
    shape = (len(clouds), n_points, 3)
    for name, index, unit in ((CLOUD_POINTS, 0, "m"), (CLOUD_NORMALS, 1, "1")):
        array = root.create_array(
            name,
            shape=shape,
            chunks=cloud_chunk_shape(len(clouds), n_points),
            dtype="float32",
            compressors=zarr_chunk_codecs(),
            attributes={"frame": "object (origin at the centre of mass)", "unit": unit},
        )
        for start in range(0, len(clouds), CLOUD_CHUNK_OBJECTS):  # whole chunks, no rewrites
            block = clouds[start : start + CLOUD_CHUNK_OBJECTS]
            array[start : start + len(block)] = np.stack(
                [np.asarray(cloud[index], dtype=np.float32) for cloud in block]
            )
    rows = root.create_array(
        CLOUD_OBJECT_ROW,
        shape=(len(clouds),),
        chunks=(len(clouds),),
        dtype="int32",
        compressors=zarr_chunk_codecs(),
    )
    rows[:] = np.asarray(object_rows, dtype=np.int32)
    return n_points


def read_cloud(path: Path, row: int) -> tuple[np.ndarray, np.ndarray]:
    """(points, normals) of experience ``row``: one chunk of each array."""
    root = zarr.open_group(Path(path), mode="r")
    return np.asarray(root[CLOUD_POINTS][row]), np.asarray(root[CLOUD_NORMALS][row])
