"""The one reader of a grasp release: ``open_release(path) -> Release``.

Everything that reads a published release goes through this object: the stream, replay,
``graspdata diff``, the HDF5 export and the checks' readers. Opening trusts nothing it
has not checked, because a reader follows every path the release names:

- the manifest is validated once against its typed model
  (:class:`graspdata.release.manifest_model.GraspManifest`, from which
  ``schemas/manifest.schema.json`` is generated); a format 2.x manifest is upgraded;
- every path it names stays inside the release (no absolute paths, ``..`` or links out);
- the files the stream reads exist with their listed sizes (and, on request, sha256);
- ``objects.parquet`` lists the kept objects in ``experience_order`` with grasp
  locations that are manifest part files, and no list column holds a null item.

A failure raises ``ReleaseFormatError`` naming the file. ``graspdata check`` remains the
full audit. The reader imports no torch, MuJoCo or check module; pydantic is imported
when a release is opened, not when this module is.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Self

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.atomic import sha256_bytes
from graspdata.release import layout
from graspdata.release.clouds import read_cloud
from graspdata.release.integrity import PARQUET_READ, read_parquet
from graspdata.release.nulls import first_null_item, part_null_item
from graspdata.release.paths import listed_file_problem, manifest_paths, path_problem

if TYPE_CHECKING:
    from graspdata.release.manifest_model import GraspManifest


def unreadable_chunk(where: Path, object_id: str, error: BaseException) -> str:
    """What to tell a reader whose Parquet page or Zarr chunk fails to decode or its
    checksum (``graspdata.release.integrity``): the file, the object and the way out."""
    return (
        f"{where}: data of {object_id} cannot be read ({type(error).__name__}: {error}); the "
        "file is damaged: run 'graspdata check' on the release and copy it again"
    )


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
        where = self.release.root / layout.CLOUDS
        try:
            points, normals = read_cloud(where, self.index)
        except (OSError, RuntimeError, ValueError) as error:
            raise ReleaseFormatError(unreadable_chunk(where, self.object_id, error)) from None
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

    @property
    def mesh_dir(self) -> Path:
        """The object's mesh, hulls and MJCF (what a re-simulation loads)."""
        return self.release.object_dir(self.object_id)

    def num_grasps(self, split: str, only_successful: bool = True) -> int:
        """Grasps of ``split``; with ``only_successful`` the successful ones only."""
        check_split(split)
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
            check_split(split)
            groups = [] if self.row_groups[split] is None else [self.row_groups[split]]
        part = self.release.parquet_file(self.grasps_file)
        wanted = list(columns) if columns is not None else None
        if not groups:  # an empty split: no row group, but the schema still holds
            return part.schema_arrow.empty_table().select(wanted or part.schema_arrow.names)
        try:
            return part.read_row_groups(groups, columns=wanted)
        except (OSError, pa.ArrowException) as error:
            where = self.release.root / self.grasps_file
            raise ReleaseFormatError(unreadable_chunk(where, self.object_id, error)) from None


@dataclass(frozen=True)
class Release:
    """A validated release folder: typed manifest, objects table, experiences in order."""

    experience_class: ClassVar[type[Experience]] = Experience

    root: Path
    manifest: GraspManifest = field(repr=False, compare=False)
    objects: pa.Table = field(repr=False, compare=False)
    content_sha256: str

    @classmethod
    def open(cls, path: str | Path, verify_hashes: bool = False) -> Self:
        """Open and validate ``RELEASES/<name>/<version>`` (see :func:`open_release`)."""
        root = Path(path).resolve()
        if not root.is_dir():
            raise ReleaseFormatError(f"{root}: not a folder")
        manifest, data = read_manifest(root)
        _check_paths(root, manifest)
        _check_read_files(root, manifest, verify_hashes)
        objects = _read_table(root / manifest.layout.objects)
        _check_objects(root, manifest, objects)
        _check_null_items(root, manifest, objects)
        return cls(root, manifest, objects, sha256_bytes(data))

    @property
    def name(self) -> str:
        return self.manifest.name

    @property
    def version(self) -> str:
        return self.manifest.version

    @property
    def joint_names(self) -> tuple[str, ...]:
        """θ order of ``joint_angles``."""
        return tuple(self.manifest.hand.joint_names)

    @property
    def points_per_cloud(self) -> int:
        return self.manifest.counts.points_per_cloud

    @property
    def includes_failures(self) -> bool:
        """Whether failed trials were released too (seed 000 releases successes only)."""
        return self.manifest.split.include_failures

    @property
    def hand_dir(self) -> Path:
        """The hand model folder shipped with the release."""
        return self.root / self.manifest.layout.hand

    @property
    def trial_params_path(self) -> Path:
        return self.root / self.manifest.simulation.trial_params

    def object_dir(self, object_id: str) -> Path:
        """``meshes/<object_id>``: the object's mesh, hulls and MJCF."""
        return self.root / self.manifest.layout.meshes / object_id

    def object_rows(self) -> dict[str, dict[str, Any]]:
        """Every object row (kept, then dropped) by ``object_id``."""
        return {row["object_id"]: row for row in self.objects.to_pylist()}

    def experiences(self) -> tuple[Experience, ...]:
        """e_1 ... e_n in manifest ``experience_order``."""
        return self._experiences

    def experience(self, object_id: str) -> Experience:
        """The experience of ``object_id``; KeyError when the object was not kept."""
        for experience in self._experiences:
            if experience.object_id == object_id:
                return experience
        raise KeyError(f"{self.root}: object {object_id!r} has no released grasps")

    @functools.cached_property
    def _experiences(self) -> tuple[Experience, ...]:
        kept = self.objects.slice(0, len(self.manifest.experience_order)).to_pylist()
        return tuple(
            self.experience_class(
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
        return pq.ParquetFile(
            self.root / relpath,
            memory_map=False,
            metadata=self.parquet_footer(relpath),
            **PARQUET_READ,
        )

    def parquet_footer(self, relpath: str) -> pq.FileMetaData:
        """A part file's parsed footer, read once per opened release.

        Parsing a footer of a few hundred row groups takes ~20 ms; DataLoader workers
        forked after the trainer's process read it start without that.
        """
        footers = self._footers
        if relpath not in footers:
            footers[relpath] = pq.read_metadata(self.root / relpath)
        return footers[relpath]

    @functools.cached_property
    def _footers(self) -> dict[str, pq.FileMetaData]:
        return {}

    def find_grasp(self, grasp_id: str) -> dict[str, Any]:
        """The record of one released grasp (reads its object's row groups only)."""
        object_id = grasp_id.rpartition("-")[0]
        grasps = self.experience(object_id).read_grasps()
        match = grasps.filter(pc.equal(grasps.column("grasp_id"), grasp_id)).to_pylist()
        if not match:
            raise KeyError(f"{self.root}: no grasp {grasp_id!r}")
        return match[0]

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


def open_release(path: str | Path, verify_hashes: bool = False) -> Release:
    """Open and validate the release folder ``RELEASES/<name>/<version>``.

    ``verify_hashes`` also compares the sha256 of every file the stream reads with the
    manifest (reads them once; about 1 s per GB).
    """
    return Release.open(path, verify_hashes)


def check_split(split: str) -> None:
    if split not in layout.SPLITS:
        raise ValueError(f"split must be one of {layout.SPLITS}, got {split!r}")


def read_manifest_json(root: Path) -> tuple[Any, bytes]:
    """The parsed ``manifest.json`` of any release kind and its bytes."""
    path = Path(root) / layout.MANIFEST
    try:
        data = path.read_bytes()
        return json.loads(data), data
    except FileNotFoundError:
        raise ReleaseFormatError(f"{path}: missing; is {root} a release folder?") from None
    except (ValueError, RecursionError) as error:  # not JSON, or nested beyond reason
        raise ReleaseFormatError(f"{path}: not valid JSON ({type(error).__name__})") from None
    except OSError as error:
        raise ReleaseFormatError(f"{path}: cannot be read ({error})") from None


def read_manifest(root: Path) -> tuple[GraspManifest, bytes]:
    """The validated, typed manifest of a grasp release and its bytes."""
    from graspdata.release.manifest_model import parse_grasp_manifest

    payload, data = read_manifest_json(root)
    kind = payload.get("kind") if isinstance(payload, dict) else None
    path = Path(root) / layout.MANIFEST
    if kind not in (None, layout.KIND):
        raise ReleaseFormatError(f"{path}: a {kind!r} release, not a grasp release")
    manifest, problems = parse_grasp_manifest(payload)
    if manifest is None and problems[0].startswith("format_version"):
        raise ReleaseFormatError(f"{path}: {problems[0]}")
    if manifest is None:
        shown = "; ".join(problems[:3]) + (f" (+{len(problems) - 3} more)" if problems[3:] else "")
        raise ReleaseFormatError(f"{path}: breaks schemas/manifest.schema.json: {shown}")
    return manifest, data


def _read_table(path: Path) -> pa.Table:
    try:
        return read_parquet(path)
    except (pa.ArrowException, OSError) as error:
        raise ReleaseFormatError(f"{path}: not a readable Parquet table ({error})") from None


def _row_groups(path: Path) -> int:
    try:
        return pq.ParquetFile(path).metadata.num_row_groups
    except (pa.ArrowException, OSError) as error:
        raise ReleaseFormatError(f"{path}: not a readable Parquet file ({error})") from None


def _check_paths(root: Path, manifest: GraspManifest) -> None:
    for where, relpath in manifest_paths(manifest.model_dump(mode="json")):
        problem = path_problem(root, relpath)
        if problem:
            raise ReleaseFormatError(f"{root / layout.MANIFEST}: {where}: {problem}")


def _check_read_files(root: Path, manifest: GraspManifest, verify_hashes: bool) -> None:
    """The files the stream reads exist with their listed size (and sha256)."""
    files = manifest.files
    clouds = manifest.layout.clouds + "/"
    wanted = [manifest.layout.objects, *manifest.layout.grasps]
    wanted += [p for p in files if p.startswith(clouds)]
    for relpath in wanted:
        entry = files.get(relpath)
        if entry is None:
            raise ReleaseFormatError(f"{root / relpath}: not listed in manifest.json files")
        sha256 = entry.sha256 if verify_hashes else None
        problem = listed_file_problem(root, relpath, entry.bytes, sha256)
        if problem is not None:
            raise ReleaseFormatError(problem)


def _check_objects(root: Path, manifest: GraspManifest, objects: pa.Table) -> None:
    path = root / manifest.layout.objects
    order = manifest.experience_order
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
    groups_of = {part: _row_groups(root / part) for part in manifest.layout.grasps}
    parts = set(groups_of)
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
            column = layout.ROW_GROUP_COLUMNS[split]
            if size is None or size < 0 or (group is None) != (size == 0):
                raise ReleaseFormatError(
                    f"{where}: {split} has {size} grasps but {column} is {group} "
                    "(a row group exactly when the split has grasps)"
                )
            if group is not None and not 0 <= group < groups_of[row["grasps_file"]]:
                raise ReleaseFormatError(
                    f"{where}: {column} {group} is not a row group of {row['grasps_file']} "
                    f"({groups_of[row['grasps_file']]} row groups)"
                )


def _check_null_items(root: Path, manifest: GraspManifest, objects: pa.Table) -> None:
    """Refuse null items in the list columns of objects.parquet and of every grasp part."""
    path = root / manifest.layout.objects
    for name in ("extents_m", "hull_vertices"):
        if name in objects.column_names:
            row = first_null_item(objects.column(name))
            if row is not None:
                object_id = objects.column("object_id")[row].as_py()
                raise ReleaseFormatError(f"{path}: object {object_id}: {name} has a null item")
    for relpath in manifest.layout.grasps:
        try:
            problem = part_null_item(root / relpath)
        except (pa.ArrowException, OSError) as error:
            problem = f"not a readable Parquet file ({error})"
        if problem:
            raise ReleaseFormatError(f"{root / relpath}: {problem}")
