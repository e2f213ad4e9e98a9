"""A workdir cache of the egad-like sources (``WORKDIR/cache/sources``).

The egad-like evaluation grid is a search: a pool of genomes is built and measured
(complexity, grasp difficulty) before the 49 cells are filled, about 8-15 CPU seconds in
the main process, for a few cells as for all. Every ``graspdata run`` and ``graspdata
objects build`` enumerates its sources before it can tell that every object folder is
already built, so a rerun of a finished run paid the search again. The sources are a
function of the arguments and of the generator's code alone, so they are cached by the
sha256 of both: the arguments, the source files of the generator and of its measures, and
the versions of the libraries they compute with. Any change to them misses the cache (a
search wasted, never a stale source). An entry is plain JSON; one that cannot be read is
ignored with a warning and written again. Deleting the folder is always safe.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from importlib import metadata
from pathlib import Path
from typing import Any

from graspdata.atomic import sha256_file, sha256_json, write_bytes_atomic
from graspdata.objects import complexity, egad_like
from graspdata.objects.sources import ObjectSource

log = logging.getLogger(__name__)

_CODE = (Path(egad_like.__file__), Path(complexity.__file__))
_LIBRARIES = ("numpy", "scipy", "scikit-image", "trimesh")
_FIELDS = {f.name for f in dataclasses.fields(ObjectSource)}


def sources_key(count: int | None, seed: int, cells: list[str] | None) -> str:
    """sha256 of everything ``egad_like.enumerate_sources(count, seed, cells)`` depends on."""
    return sha256_json(
        {
            "arguments": {"count": count, "seed": seed, "cells": cells},
            "generator_version": egad_like.GENERATOR_VERSION,
            "code": {path.name: sha256_file(path) for path in _CODE},
            "libraries": {name: _version(name) for name in _LIBRARIES},
        }
    )


def egad_like_sources(
    count: int | None, seed: int, cells: list[str] | None, cache_dir: Path | None
) -> list[ObjectSource]:
    """``egad_like.enumerate_sources(count, seed, cells)``, from ``cache_dir`` when it
    holds them (None caches nothing). A failure to write the entry is a warning."""
    if cache_dir is None:
        return egad_like.enumerate_sources(count, seed, cells)
    path = Path(cache_dir) / f"egad-like-{sources_key(count, seed, cells)}.json"
    if path.is_file():
        found = _read_entry(path)
        if found is not None:
            return found
    sources = egad_like.enumerate_sources(count, seed, cells)
    entry = {"sources": [dataclasses.asdict(source) for source in sources]}
    try:
        write_bytes_atomic(path, json.dumps(entry, allow_nan=False).encode())
    except OSError as error:
        log.warning("%s: cannot cache the egad-like sources (%s); continuing without", path, error)
    return sources


def _read_entry(path: Path) -> list[ObjectSource] | None:
    try:
        rows = json.loads(path.read_text())["sources"]
        if not isinstance(rows, list):
            raise ValueError("'sources' is not a list")
        return [_source(row) for row in rows]
    except (OSError, ValueError, KeyError, TypeError) as error:
        log.warning("%s: unreadable cached sources (%s); searching again", path, error)
        return None


def _source(row: Any) -> ObjectSource:
    if not isinstance(row, dict) or set(row) != _FIELDS:
        raise ValueError("an entry is not an object source")
    if not isinstance(row["params"], dict):
        raise ValueError("an entry's params are not an object")
    return ObjectSource(**row)


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None
