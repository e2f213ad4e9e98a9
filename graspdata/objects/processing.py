"""Per-object processing: raw mesh -> simulation-ready object folder.

``process_object`` is the unit of work an executor runs. It is cached by a
content hash (source bytes + processing settings + code version): when the
object's folder already holds a ``meta.json`` with the same key, nothing is
recomputed. Every outcome, including a rejection, is a record; an exception
escapes only for infrastructure failures (disk full, ...). A build whose mesh, coacd
settings and seed are unchanged takes its hulls from the job's decomposition cache
(``graspdata.objects.hull_cache``) instead of running coacd again.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import trimesh

from graspdata.atomic import atomic_dir, sha256_bytes, sha256_file, sha256_json
from graspdata.config import ProcessingConfig
from graspdata.objects.decomposition import hull_gap_m
from graspdata.objects.hull_cache import cached_decompose
from graspdata.objects.mjcf import MJCF_NAME, VISUAL_MESH, hull_file_name, object_mjcf
from graspdata.objects.pointcloud import sample_surface_cloud
from graspdata.objects.repair import MeshRejected, validate_and_repair
from graspdata.objects.sources import ObjectSource, read_raw_mesh

# Bump when processing changes its output for the same input: invalidates caches.
# 2: vertices merged by position (textured OBJ seams), closing zero-area faces kept,
# checks against the source, given scales.
PROCESSING_VERSION = 3
META_NAME = "meta.json"
CLOUD_NAME = "cloud.npz"

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ObjectJob:
    """Everything a worker needs to process one object (picklable).

    ``decompositions_dir``: the decomposition cache (``WORKDIR/cache/decompositions``);
    None decomposes every build afresh.
    """

    source: ObjectSource
    processing: ProcessingConfig
    objects_dir: Path
    decompositions_dir: Path | None = None


@dataclass(frozen=True)
class ObjectOutcome:
    """A worker's answer: the table row, whether it came from cache, timings (s).

    ``hulls_cached``: a build that took its hulls from the decomposition cache.
    """

    record: dict[str, Any]
    cache_hit: bool
    seconds: dict[str, float]
    hulls_cached: bool = False


def cache_key(source: ObjectSource, source_sha256: str, config: ProcessingConfig) -> str:
    """Hash of everything that determines an object's processed output."""
    return sha256_json(
        {
            "processing_version": PROCESSING_VERSION,
            "object_id": source.object_id,
            "source_sha256": source_sha256,
            "mass_kg": source.mass_kg,
            "scale": source.scale,
            "processing": config.model_dump(mode="json"),
        }
    )


def empty_record(source: ObjectSource) -> dict[str, Any]:
    """A table row with only the identity filled in (status rejected until processed)."""
    return {
        "object_id": source.object_id,
        "name": source.name,
        "source": source.source,
        "family": source.family,
        "source_path": source.source_path,
        "source_sha256": None,
        "scale": None,
        "extents_m": None,
        "mass_kg": None,
        "volume_m3": None,
        "density_kg_m3": None,
        "n_hulls": None,
        "hull_vertices": None,
        "hull_volume_ratio": None,
        "hull_gap_m": None,
        "n_points": None,
        "status": "rejected",
        "error": None,
        "cache_key": None,
    }


def _read_cached(object_dir: Path, key: str) -> dict[str, Any] | None:
    meta_path = object_dir / META_NAME
    if not meta_path.is_file():
        return None
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    record = meta.get("record")
    if not record or record.get("cache_key") != key:
        return None
    changed = _changed_files(object_dir, meta.get("files") or {})
    if changed:
        log.warning("%s: %s changed since it was built; building it again", object_dir, changed)
        return None
    return record


def _changed_files(object_dir: Path, files: dict[str, str]) -> str | None:
    """The first recorded file of a cached folder that is missing or differs, or None.

    Folders built before the hashes were recorded have none to compare.
    """
    for name, digest in sorted(files.items()):
        path = object_dir / name
        if not path.is_file() or sha256_file(path) != digest:
            return name
    return None


def _mass_properties(
    mesh: trimesh.Trimesh, source: ObjectSource, config: ProcessingConfig
) -> tuple[float, float, np.ndarray]:
    """(mass kg, density kg/m3, inertia about the COM kg m2) from a given mass or density."""
    volume = float(mesh.volume)
    density = source.mass_kg / volume if source.mass_kg else config.density_kg_m3
    mesh.density = density
    inertia = np.asarray(mesh.moment_inertia, dtype=np.float64)
    eigenvalues = np.linalg.eigvalsh(inertia) if np.isfinite(inertia).all() else [np.nan]
    if not np.all(np.isfinite(eigenvalues)) or min(eigenvalues) <= 0.0:
        raise MeshRejected(
            "inertia is not positive definite (the mesh is not a closed solid): "
            f"eigenvalues {', '.join(f'{e:.3g}' for e in eigenvalues)} kg m2"
        )
    return density * volume, density, inertia


def _write_object_folder(
    target: Path,
    mesh: trimesh.Trimesh,
    hulls: list[trimesh.Trimesh],
    points: np.ndarray,
    normals: np.ndarray,
    mjcf_text: str,
    meta: dict[str, Any],
) -> None:
    """Write all files of one object atomically (a folder replaced as a whole)."""
    with atomic_dir(target) as tmp:
        mesh.export(tmp / VISUAL_MESH, file_type="obj", include_normals=False)
        for index, hull in enumerate(hulls):
            hull.export(tmp / hull_file_name(index), file_type="stl")
        np.savez(tmp / CLOUD_NAME, points=points, normals=normals)
        (tmp / MJCF_NAME).write_text(mjcf_text)
        mujoco.MjModel.from_xml_path(str(tmp / MJCF_NAME))  # MuJoCo must accept the hulls
        files = {path.name: sha256_file(path) for path in sorted(tmp.iterdir())}
        meta = {**meta, "files": files}
        (tmp / META_NAME).write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _write_rejection(target: Path, record: dict[str, Any]) -> None:
    with atomic_dir(target) as tmp:
        meta = {"record": record}
        (tmp / META_NAME).write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _cloud_seed(key: str) -> int:
    return int(key[:16], 16)


def _build(
    job: ObjectJob, record: dict[str, Any], data: bytes, file_type: str
) -> tuple[dict[str, float], bool]:
    """Process one object into its folder; fills ``record``; returns timings and whether
    the hulls came from the decomposition cache."""
    from graspdata.objects.sources import RawMesh

    config = job.processing
    seconds: dict[str, float] = {}
    start = time.perf_counter()
    repaired = validate_and_repair(RawMesh(data, file_type), config, job.source.scale)
    mesh = repaired.mesh
    mesh.apply_translation(-mesh.center_mass)  # canonical frame: origin at the centre of mass
    mass_kg, density, inertia = _mass_properties(mesh, job.source, config)
    seconds["repair"] = time.perf_counter() - start
    start = time.perf_counter()
    decomposition, hulls_cached = cached_decompose(mesh, config.coacd, job.decompositions_dir)
    seconds["decompose"] = time.perf_counter() - start
    start = time.perf_counter()
    points, normals = sample_surface_cloud(
        mesh, config.point_count, config.point_sampling, seed=_cloud_seed(record["cache_key"])
    )
    seconds["cloud"] = time.perf_counter() - start
    record.update(
        scale=repaired.scale,
        extents_m=[float(x) for x in mesh.extents],
        mass_kg=mass_kg,
        volume_m3=float(mesh.volume),
        density_kg_m3=density,
        n_hulls=len(decomposition.hulls),
        hull_vertices=decomposition.hull_vertex_counts,
        hull_volume_ratio=decomposition.volume_ratio(float(mesh.volume)),
        hull_gap_m=hull_gap_m(mesh, decomposition.hulls, seed=_cloud_seed(record["cache_key"])),
        n_points=len(points),
        status="repaired" if repaired.repaired else "ok",
        error="; ".join(repaired.notes) if repaired.notes else None,
    )
    mjcf_text = object_mjcf(job.source.object_id, mass_kg, inertia, len(decomposition.hulls))
    meta = {
        "record": record,
        "generator": job.source.generator,
        "params": dict(job.source.params),
        "inertia_kg_m2": inertia.tolist(),
        "processing": config.model_dump(mode="json"),
        "processing_version": PROCESSING_VERSION,
    }
    start = time.perf_counter()
    _write_object_folder(
        job.objects_dir / job.source.object_id,
        mesh,
        decomposition.hulls,
        points,
        normals,
        mjcf_text,
        meta,
    )
    seconds["write"] = time.perf_counter() - start
    return seconds, hulls_cached


def process_object(job: ObjectJob) -> ObjectOutcome:
    """Validate, repair, decompose and sample one object; cached by content hash."""
    record = empty_record(job.source)
    object_dir = job.objects_dir / job.source.object_id
    try:
        raw = read_raw_mesh(job.source)
    except (OSError, ValueError) as exc:
        record["error"] = f"cannot read source: {exc}"
        return ObjectOutcome(record, cache_hit=False, seconds={})
    record["source_sha256"] = sha256_bytes(raw.data)
    key = cache_key(job.source, record["source_sha256"], job.processing)
    record["cache_key"] = key
    cached = _read_cached(object_dir, key)
    if cached is not None:
        # the content is the cached one; where it was found is this run's (a moved folder)
        cached.update({name: record[name] for name in _IDENTITY_FIELDS})
        return ObjectOutcome(cached, cache_hit=True, seconds={})
    try:
        seconds, hulls_cached = _build(job, record, raw.data, raw.file_type)
    except MeshRejected as exc:
        return _rejected(object_dir, record, str(exc))
    except (ValueError, RuntimeError) as exc:  # coacd or MuJoCo refused the geometry
        return _rejected(object_dir, record, f"{type(exc).__name__}: {exc}".splitlines()[0])
    return ObjectOutcome(record, cache_hit=False, seconds=seconds, hulls_cached=hulls_cached)


# What a cached record takes from the current source rather than from its build.
_IDENTITY_FIELDS = ("name", "source", "family", "source_path")


def _rejected(object_dir: Path, record: dict[str, Any], reason: str) -> ObjectOutcome:
    """A rejected row: identity and hashes only, none of a half-finished build's figures."""
    blank = {name: value for name, value in record.items() if name not in _KEPT_ON_REJECTION}
    record.update({name: None for name in blank}, status="rejected", error=reason)
    _write_rejection(object_dir, record)
    return ObjectOutcome(record, cache_hit=False, seconds={})


_KEPT_ON_REJECTION = (*_IDENTITY_FIELDS, "object_id", "source_sha256", "cache_key")
