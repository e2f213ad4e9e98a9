"""A content-addressed cache of convex decompositions (``WORKDIR/cache/decompositions``).

coacd is the expensive step of the object stage (seconds per object), and an object
folder's cache key holds every processing setting: a new point count, point sampling or
density would otherwise run coacd again for every object although the hulls cannot
change. The hulls depend only on what ``decompose`` receives, so they are cached by the
sha256 of exactly that: the repaired, centred mesh's vertex and face bytes, the coacd
settings, the seed, ``DECOMPOSITION_VERSION`` and the versions of the libraries that
compute them (coacd, and trimesh and scipy for the reduced hulls).

An entry is ``<key>.npz`` of plain arrays (read with ``allow_pickle=False``): per hull its
vertices, faces and face normals exactly as the fresh build held them, and whether the
input was nearly convex. A hull is rebuilt from them as a ``trimesh.Trimesh`` without
processing, with its face normals given, so its STL bytes, volume and every figure
computed from it are those of the fresh hull (the normals are stored because the STL
writes them and ``trimesh.convex.convex_hull`` computes them its own way, which
recomputing from the faces need not repeat to the last bit). An entry that cannot be read,
or does not hold such hulls, is ignored with a warning, computed again and overwritten.
Deleting the folder is always safe: the next build recomputes what it needs.
"""

from __future__ import annotations

import hashlib
import logging
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import trimesh

from graspdata.atomic import atomic_path, canonical_json
from graspdata.config import CoacdConfig
from graspdata.objects.decomposition import Decomposition, decompose

# Bump when ``decompose`` (or ``reduce_hull``) gives other hulls for the same mesh, coacd
# settings and seed, or when an entry's layout changes: every entry is then missed (and
# left unused on disk: delete the folder to reclaim it).
DECOMPOSITION_VERSION = 1
_LIBRARIES = ("coacd", "trimesh", "scipy")

log = logging.getLogger(__name__)


def decomposition_key(mesh: trimesh.Trimesh, config: CoacdConfig, seed: int = 0) -> str:
    """sha256 of everything that determines ``decompose(mesh, config, seed)``."""
    vertices, faces = _decompose_input(mesh)
    header = {
        "decomposition_version": DECOMPOSITION_VERSION,
        "libraries": {name: _version(name) for name in _LIBRARIES},
        "coacd": config.model_dump(mode="json"),
        "seed": seed,
        "vertices": [vertices.dtype.str, list(vertices.shape)],
        "faces": [faces.dtype.str, list(faces.shape)],
    }
    digest = hashlib.sha256(canonical_json(header).encode())
    digest.update(vertices.tobytes())
    digest.update(faces.tobytes())
    return digest.hexdigest()


def cached_decompose(
    mesh: trimesh.Trimesh, config: CoacdConfig, cache_dir: Path | None, seed: int = 0
) -> tuple[Decomposition, bool]:
    """``decompose(mesh, config, seed)``, from ``cache_dir`` when it holds it.

    Returns the decomposition and whether it came from the cache; ``cache_dir`` None
    caches nothing. A failure to write an entry is a warning: the hulls are still good.
    """
    if cache_dir is None:
        return decompose(mesh, config, seed), False
    path = Path(cache_dir) / f"{decomposition_key(mesh, config, seed)}.npz"
    if path.is_file():
        found = _read_entry(path)
        if found is not None:
            return found, True
    decomposition = decompose(mesh, config, seed)
    try:
        _write_entry(path, decomposition)
    except OSError as error:
        log.warning("%s: cannot cache the decomposition (%s); continuing without", path, error)
    return decomposition, False


def _decompose_input(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """The arrays ``decompose`` hands coacd, C-contiguous for hashing."""
    vertices = np.ascontiguousarray(np.asarray(mesh.vertices, dtype=np.float64))
    return vertices, np.ascontiguousarray(np.asarray(mesh.faces))


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _write_entry(path: Path, decomposition: Decomposition) -> None:
    arrays: dict[str, np.ndarray] = {
        "convex_input": np.array(decomposition.convex_input),
        "n_hulls": np.array(len(decomposition.hulls), dtype=np.int64),
    }
    for index, hull in enumerate(decomposition.hulls):
        arrays[f"hull_{index:03d}_vertices"] = np.asarray(hull.vertices, dtype=np.float64)
        arrays[f"hull_{index:03d}_faces"] = np.asarray(hull.faces, dtype=np.int64)
        arrays[f"hull_{index:03d}_face_normals"] = np.asarray(hull.face_normals, dtype=np.float64)
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **arrays)


def _read_entry(path: Path) -> Decomposition | None:
    """The entry's decomposition, or None (with a warning) when it is not a sound one."""
    try:
        with np.load(path, allow_pickle=False) as entry:
            n_hulls = int(entry["n_hulls"])
            if n_hulls < 1:
                raise ValueError(f"{n_hulls} hulls")
            convex = entry["convex_input"]
            if convex.dtype != np.bool_ or convex.shape != ():
                raise ValueError("convex_input is not one bool")
            hulls = [_hull(entry, index) for index in range(n_hulls)]
            if len(entry.files) != 2 + 3 * n_hulls:
                raise ValueError(f"{len(entry.files)} arrays for {n_hulls} hulls")
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as error:
        log.warning("%s: unusable cached decomposition (%s); decomposing again", path, error)
        return None
    return Decomposition(hulls=hulls, convex_input=bool(convex))


def _hull(entry: np.lib.npyio.NpzFile, index: int) -> trimesh.Trimesh:
    name = f"hull_{index:03d}"
    vertices = entry[f"{name}_vertices"]
    faces = entry[f"{name}_faces"]
    normals = entry[f"{name}_face_normals"]
    if vertices.dtype != np.float64 or vertices.ndim != 2 or vertices.shape[1] != 3:
        raise ValueError(f"{name}: vertices are not n x 3 float64")
    if faces.dtype != np.int64 or faces.ndim != 2 or faces.shape[1] != 3 or not len(faces):
        raise ValueError(f"{name}: faces are not n x 3 int64")
    if faces.min() < 0 or faces.max() >= len(vertices) or not np.isfinite(vertices).all():
        raise ValueError(f"{name}: faces index no vertex, or vertices are not finite")
    if normals.shape != faces.shape or normals.dtype != np.float64:
        raise ValueError(f"{name}: face normals do not match the faces")
    hull = trimesh.Trimesh(vertices=vertices, faces=faces, face_normals=normals, process=False)
    if not np.array_equal(np.asarray(hull.face_normals), normals) or not hull.volume > 0:
        raise ValueError(f"{name}: the face normals are not the faces' own, or no volume")
    return hull
