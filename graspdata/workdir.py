"""A workdir's layout: where each stage's outputs live, and the cache key they carry.

Every stage writes its Parquet outputs with the sha256 of their inputs under
``CACHE_KEY_METADATA`` in the file's schema metadata; a rerun (and ``graspdata status``)
compares the stored key with the one the current inputs give. Stages, status and the
release read these names from here, so no stage imports another for its paths.
"""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

# The resolved config of the last ``graspdata run``.
RESOLVED_CONFIG = "pipeline.resolved.json"
OBJECTS_DIR = "objects"
CANDIDATES_DIR = "candidates"
TRIALS_DIR = "trials"
DATASET_DIR = "dataset"
TACTILE_DIR = "tactile"
CORNELL_DIR = "cornell"
# Caches of intermediate results that no release copies (safe to delete between runs).
CACHE_DIR = "cache"
# The folders the stages write below a workdir (what a run may clean of a killed run's
# temporaries; an evaluation's output folder inside a workdir is not one of them).
STAGE_FOLDERS = (
    OBJECTS_DIR,
    CANDIDATES_DIR,
    TRIALS_DIR,
    DATASET_DIR,
    TACTILE_DIR,
    CORNELL_DIR,
    CACHE_DIR,
)


def stage_folders(workdir: Path) -> list[Path]:
    """The stage folders of ``workdir`` that exist."""
    return [Path(workdir) / name for name in STAGE_FOLDERS if (Path(workdir) / name).is_dir()]


CACHE_KEY_METADATA = b"graspdata.cache_key"
HAND_METADATA = b"graspdata.hand"  # the hand a candidates file was sampled for


def objects_dir(workdir: Path) -> Path:
    """``WORKDIR/objects``: one folder per object and the object table."""
    return Path(workdir) / OBJECTS_DIR


def sources_cache_dir(workdir: Path) -> Path:
    """``WORKDIR/cache/sources``: procedural object sources whose enumeration is a search
    (the egad-like grid), by the sha256 of its arguments and code."""
    return Path(workdir) / CACHE_DIR / "sources"


def decompositions_dir(workdir: Path) -> Path:
    """``WORKDIR/cache/decompositions``: ``<key>.npz``, an object's convex hulls by the
    sha256 of what decomposed them (the object stage reuses them when only settings the
    hulls do not depend on change; no release copies them)."""
    return Path(workdir) / CACHE_DIR / "decompositions"


def candidates_dir(workdir: Path) -> Path:
    """``WORKDIR/candidates``: ``<object_id>.parquet`` of the sampling stage."""
    return Path(workdir) / CANDIDATES_DIR


def trials_dir(workdir: Path) -> Path:
    """``WORKDIR/trials``: ``<object_id>.parquet`` and ``trial_params.json``."""
    return Path(workdir) / TRIALS_DIR


def trial_path(workdir: Path, object_id: str) -> Path:
    """``WORKDIR/trials/<object_id>.parquet``."""
    return trials_dir(workdir) / f"{object_id}.parquet"


def dataset_dir(workdir: Path) -> Path:
    """``WORKDIR/dataset``: the filter and split stages' inspectable outputs."""
    return Path(workdir) / DATASET_DIR


def tactile_dir(workdir: Path) -> Path:
    """``WORKDIR/tactile``: the visual-tactile stage's shards."""
    return Path(workdir) / TACTILE_DIR


def read_cache_key(path: Path) -> str | None:
    """The cache key stored in a Parquet file's schema, or None if absent or unreadable."""
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowInvalid):
        return None
    key = metadata.get(CACHE_KEY_METADATA)
    return key.decode() if key else None


def candidates_hands(workdir: Path) -> set[str]:
    """The hands the candidate files of ``workdir`` were sampled for (empty if none say)."""
    hands = set()
    for path in sorted(candidates_dir(workdir).glob("*.parquet")):
        try:
            name = (pq.read_schema(path).metadata or {}).get(HAND_METADATA)
        except (OSError, pa.ArrowInvalid):
            continue
        if name:
            hands.add(name.decode())
    return hands


def with_cache_key(table: pa.Table, key: str) -> pa.Table:
    """``table`` with ``key`` as its schema's cache key (other metadata dropped)."""
    return table.replace_schema_metadata({CACHE_KEY_METADATA: key.encode()})
