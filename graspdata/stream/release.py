"""Open a published release for training: ``open_release(path) -> Release``.

Opening trusts nothing it has not checked, because a trainer reads every path the
release names: the manifest must obey its schema and the layout major version, every
path it names must stay inside the release (no absolute paths, ``..`` or links out),
the files the stream reads must exist with their listed sizes (and, on request, their
sha256), and ``objects.parquet`` must list the kept objects in ``experience_order``
with grasp locations that are manifest part files. A failure raises
``ReleaseFormatError`` naming the file. ``graspdata check`` remains the full audit.

``Release.experiences()`` are e_1 ... e_n in manifest order; each ``Experience`` reads
its cloud and grasps lazily, so opening a 1M-grasp release reads only two small files.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.atomic import sha256_bytes, sha256_file
from graspdata.release import layout
from graspdata.release.clouds import read_cloud
from graspdata.release.manifest import manifest_schema_problems
from graspdata.release.paths import manifest_paths, path_problem

if TYPE_CHECKING:
    from graspdata.stream.datasets import ExperienceDataset


class ReleaseFormatError(ValueError):
    """A release that cannot be read safely; the message names the file and the reason."""


@dataclass(frozen=True)
class Experience:
    """One experience e_i: one object's grasps, split train/val/test, and its cloud.

    ``index`` is the 0-based position in the stream (e_1 has index 0). Counts come from
    ``objects.parquet``; ``points``/``normals`` are read from ``clouds.zarr`` on first use.
    """

    release: Release = field(repr=False, compare=False)
    index: int
    object_id: str
    grasps_file: str
    row_groups: dict[str, int | None]  # split -> row group of grasps_file (None: no rows)
    split_sizes: dict[str, int] = field(compare=False)

    @functools.cached_property
    def _cloud(self) -> tuple[np.ndarray, np.ndarray]:
        points, normals = read_cloud(self.release.root / layout.CLOUDS, self.index)
        points.flags.writeable = normals.flags.writeable = False  # shared: copy to change
        return points, normals

    @property
    def points(self) -> np.ndarray:
        """The object's complete surface cloud ``(N, 3)`` float32, object frame, metres."""
        return self._cloud[0]

    @property
    def normals(self) -> np.ndarray:
        """Unit outward normals ``(N, 3)`` float32 of ``points``."""
        return self._cloud[1]

    def num_grasps(self, split: str, only_successful: bool = True) -> int:
        """Grasps of ``split``; with ``only_successful`` the successful ones only."""
        _check_split(split)
        if not only_successful or not self.release.includes_failures:
            return self.split_sizes[split]
        return self.release.successful_counts()[self.index][layout.SPLITS.index(split)]

    def read_grasps(
        self, columns: Sequence[str] | None = None, split: str | None = None
    ) -> pa.Table:
        """The object's grasps (all splits, or one ``split``) as an Arrow table."""
        if split is None:
            groups = [g for g in self.row_groups.values() if g is not None]
        else:
            _check_split(split)
            groups = [] if self.row_groups[split] is None else [self.row_groups[split]]
        part = self.release.parquet_file(self.grasps_file)
        wanted = list(columns) if columns is not None else None
        if not groups:  # an empty split: no row group, but the schema still holds
            return part.schema_arrow.empty_table().select(wanted or part.schema_arrow.names)
        return part.read_row_groups(groups, columns=wanted)

    def dataset(self, split: str, only_successful: bool = True) -> ExperienceDataset:
        """A map-style ``torch.utils.data.Dataset`` of this experience's grasps of ``split``."""
        from graspdata.stream.datasets import ExperienceDataset

        return ExperienceDataset(self, split, only_successful)


@dataclass(frozen=True)
class Release:
    """A validated release folder: manifest, objects table, experiences in stream order."""

    root: Path
    manifest: dict[str, Any] = field(repr=False, compare=False)
    objects: pa.Table = field(repr=False, compare=False)
    content_sha256: str

    @property
    def name(self) -> str:
        return str(self.manifest["name"])

    @property
    def version(self) -> str:
        return str(self.manifest["version"])

    @property
    def joint_names(self) -> tuple[str, ...]:
        """θ order of ``joint_angles``."""
        return tuple(self.manifest["hand"]["joint_names"])

    @property
    def points_per_cloud(self) -> int:
        return int(self.manifest["counts"]["points_per_cloud"])

    @property
    def includes_failures(self) -> bool:
        """Whether failed trials were released too (seed 000 releases successes only)."""
        return bool(self.manifest["split"]["include_failures"])

    def experiences(self) -> tuple[Experience, ...]:
        """e_1 ... e_n in manifest ``experience_order``."""
        return self._experiences

    @functools.cached_property
    def _experiences(self) -> tuple[Experience, ...]:
        kept = self.objects.slice(0, len(self.manifest["experience_order"])).to_pylist()
        return tuple(
            Experience(
                release=self,
                index=row["experience_index"],
                object_id=row["object_id"],
                grasps_file=row["grasps_file"],
                row_groups={s: row[layout.ROW_GROUP_COLUMNS[s]] for s in layout.SPLITS},
                split_sizes={s: int(row[f"n_{s}"]) for s in layout.SPLITS},
            )
            for row in kept
        )

    def parquet_file(self, relpath: str) -> pq.ParquetFile:
        """A grasp part file (opened per call; the stream keeps its own handles)."""
        return pq.ParquetFile(self.root / relpath, memory_map=False)

    def successful_counts(self) -> tuple[tuple[int, int, int], ...]:
        """Successful grasps per experience and split (train, val, test).

        Only needed when failures were released; reads two small columns of every part
        once per opened release.
        """
        return self._successful_counts

    @functools.cached_property
    def _successful_counts(self) -> tuple[tuple[int, int, int], ...]:
        counts = []
        for experience in self.experiences():
            table = experience.read_grasps(["split", "success"])
            success = table.column("success")
            counts.append(
                tuple(
                    int(pc.sum(pc.and_(pc.equal(table.column("split"), s), success)).as_py() or 0)
                    for s in layout.SPLITS
                )
            )
        return tuple(counts)


def _check_split(split: str) -> None:
    if split not in layout.SPLITS:
        raise ValueError(f"split must be one of {layout.SPLITS}, got {split!r}")


def _read_manifest(root: Path) -> tuple[dict[str, Any], bytes]:
    path = root / layout.MANIFEST
    try:
        data = path.read_bytes()
        manifest = json.loads(data)
    except FileNotFoundError:
        raise ReleaseFormatError(f"{path}: missing; is {root} a release folder?") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ReleaseFormatError(f"{path}: not valid JSON ({error})") from None
    problems = manifest_schema_problems(manifest)
    if problems:
        shown = "; ".join(problems[:3]) + (f" (+{len(problems) - 3} more)" if problems[3:] else "")
        raise ReleaseFormatError(f"{path}: breaks schemas/manifest.schema.json: {shown}")
    major = manifest["format_version"].split(".")[0]
    if major != layout.FORMAT_VERSION.split(".")[0]:
        raise ReleaseFormatError(
            f"{path}: format_version {manifest['format_version']} cannot be read by this "
            f"graspdata (reads {layout.FORMAT_VERSION.split('.')[0]}.x)"
        )
    return manifest, data


def _check_paths(root: Path, manifest: dict[str, Any]) -> None:
    for where, relpath in manifest_paths(manifest):
        problem = path_problem(root, relpath)
        if problem:
            raise ReleaseFormatError(f"{root / layout.MANIFEST}: {where}: {problem}")


def _check_read_files(root: Path, manifest: dict[str, Any], verify_hashes: bool) -> None:
    """The files the stream reads exist with their listed size (and sha256)."""
    files = manifest["files"]
    clouds = manifest["layout"]["clouds"] + "/"
    wanted = [manifest["layout"]["objects"], *manifest["layout"]["grasps"]]
    wanted += [p for p in files if p.startswith(clouds)]
    for relpath in wanted:
        path, entry = root / relpath, files.get(relpath)
        if entry is None:
            raise ReleaseFormatError(f"{path}: not listed in manifest.json files")
        if not path.is_file():
            raise ReleaseFormatError(f"{path}: listed in manifest.json but missing")
        if path.stat().st_size != entry["bytes"]:
            raise ReleaseFormatError(
                f"{path}: {path.stat().st_size} bytes, manifest.json says {entry['bytes']}"
            )
        if verify_hashes and sha256_file(path) != entry["sha256"]:
            raise ReleaseFormatError(f"{path}: sha256 differs from manifest.json")


def _check_objects(root: Path, manifest: dict[str, Any], objects: pa.Table) -> None:
    path = root / manifest["layout"]["objects"]
    order = manifest["experience_order"]
    needed = ["object_id", "experience_index", "grasps_file"]
    needed += [f"n_{s}" for s in layout.SPLITS] + list(layout.ROW_GROUP_COLUMNS.values())
    missing = [c for c in needed if c not in objects.column_names]
    if missing:
        raise ReleaseFormatError(f"{path}: missing columns {missing}")
    kept = objects.slice(0, len(order)).select(needed).to_pylist()
    if [row["object_id"] for row in kept] != order:
        raise ReleaseFormatError(
            f"{path}: rows do not start with the manifest's experience_order objects"
        )
    parts = set(manifest["layout"]["grasps"])
    for index, row in enumerate(kept):
        where = f"{path}: {row['object_id']}"
        if row["experience_index"] != index:
            raise ReleaseFormatError(
                f"{where}: experience_index {row['experience_index']} != {index}"
            )
        if row["grasps_file"] not in parts:
            raise ReleaseFormatError(
                f"{where}: grasps_file {row['grasps_file']!r} is not a manifest grasp part"
            )
        for split in layout.SPLITS:
            size, group = row[f"n_{split}"], row[layout.ROW_GROUP_COLUMNS[split]]
            if size is None or (group is None) != (size == 0):
                raise ReleaseFormatError(
                    f"{where}: {split} has {size} grasps but {layout.ROW_GROUP_COLUMNS[split]} "
                    f"is {group} (a row group exactly when the split has grasps)"
                )


def open_release(path: str | Path, verify_hashes: bool = False) -> Release:
    """Open and validate the release folder ``RELEASES/<name>/<version>``.

    ``verify_hashes`` also compares the sha256 of every file the stream reads with the
    manifest (reads them once; about 1 s per GB).
    """
    root = Path(path).resolve()
    if not root.is_dir():
        raise ReleaseFormatError(f"{root}: not a folder")
    manifest, data = _read_manifest(root)
    _check_paths(root, manifest)
    _check_read_files(root, manifest, verify_hashes)
    objects = pq.read_table(root / manifest["layout"]["objects"])
    _check_objects(root, manifest, objects)
    _check_null_items(root, manifest, objects)
    return Release(root, manifest, objects, sha256_bytes(data))


def _check_null_items(root: Path, manifest: dict[str, Any], objects: pa.Table) -> None:
    """Refuse null items in the list columns of objects.parquet and of every grasp part.

    A grasp part is read only where its column statistics count nulls (a released
    failure's null pose is counted too): a release of successes costs the footers alone.
    """
    from graspdata.stream.columns import LIST_COLUMNS, NullItemError, check_null_items

    path = root / manifest["layout"]["objects"]
    for name in ("extents_m", "hull_vertices"):
        if name not in objects.column_names:
            continue
        column = objects.column(name).combine_chunks()
        flat = pc.list_flatten(column)
        if flat.null_count:
            first = np.flatnonzero(flat.is_null().to_numpy(zero_copy_only=False))[0]
            row = int(pc.list_parent_indices(column).to_numpy()[first])
            object_id = objects.column("object_id")[row].as_py()
            raise ReleaseFormatError(f"{path}: object {object_id}: {name} has a null item")
    for relpath in manifest["layout"]["grasps"]:
        parquet = pq.ParquetFile(root / relpath)
        for group in range(parquet.metadata.num_row_groups):
            if not _counts_nulls(parquet.metadata.row_group(group), LIST_COLUMNS):
                continue
            table = parquet.read_row_group(group, columns=["grasp_id", *LIST_COLUMNS])
            try:
                check_null_items(table)
            except NullItemError as error:
                raise ReleaseFormatError(f"{root / relpath}: {error}") from None


def _counts_nulls(group: pq.RowGroupMetaData, columns: tuple[str, ...]) -> bool:
    """Whether a row group's statistics count a null in one of ``columns`` (or cannot tell)."""
    for index in range(group.num_columns):
        chunk = group.column(index)
        if chunk.path_in_schema.split(".", 1)[0] in columns:
            stats = chunk.statistics
            if stats is None or not stats.has_null_count or stats.null_count:
                return True
    return False
