"""``manifest.json``: identity, provenance, counts and the sha256 of every other file.

The manifest holds no timestamp and is written with sorted keys, so the same inputs
give the same bytes and its own sha256 is the content hash of the whole release.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from graspdata.atomic import sha256_file
from graspdata.release.layout import MANIFEST, MANIFEST_SCHEMA
from graspdata.schemas import load_schema


def software_versions() -> dict[str, str]:
    """Versions of the packages whose output ends up in the release files."""
    import mujoco
    import numpy
    import pyarrow
    import zarr

    from graspdata import __version__

    return {
        "graspdata": __version__,
        "mujoco": mujoco.__version__,
        "numpy": numpy.__version__,
        "pyarrow": pyarrow.__version__,
        "zarr": zarr.__version__,
    }


def release_symlinks(root: Path) -> list[str]:
    """Release-relative paths of every symlink under ``root``, to a file or a folder.

    ``os.walk`` lists a link to a folder among the folders and never enters it, so a
    walk over files alone does not see it (nor what it points at).
    """
    root = Path(root)
    links = []
    for folder, dirs, names in os.walk(root):
        for name in (*dirs, *names):
            path = Path(folder) / name
            if path.is_symlink():
                links.append(path.relative_to(root).as_posix())
    return sorted(links)


def list_files(root: Path) -> dict[str, dict[str, Any]]:
    """``{relpath: {sha256, bytes}}`` for every file under ``root`` except the manifest.

    A release holds plain files and folders only: a symlink is a ``ValueError`` (what it
    points at could change under an unchanged manifest).
    """
    root = Path(root)
    links = release_symlinks(root)
    if links:
        raise ValueError(f"{root}: a release holds no symlinks; found {', '.join(links[:5])}")
    files: dict[str, dict[str, Any]] = {}
    for folder, _, names in os.walk(root):
        for name in names:
            path = Path(folder) / name
            relpath = path.relative_to(root).as_posix()
            if relpath != MANIFEST:
                files[relpath] = {"sha256": sha256_file(path), "bytes": path.stat().st_size}
    return dict(sorted(files.items()))


def manifest_bytes(manifest: dict[str, Any]) -> bytes:
    """The exact bytes written to ``manifest.json`` (indented, keys sorted)."""
    return (json.dumps(manifest, indent=2, sort_keys=True, ensure_ascii=False) + "\n").encode()


def manifest_schema_problems(manifest: Any, schema_name: str = MANIFEST_SCHEMA) -> list[str]:
    """Every way ``manifest`` breaks ``schemas/<schema_name>.schema.json``, one line each."""
    import jsonschema  # only when a manifest is validated: keeps ``graspdata.stream`` light

    validator = jsonschema.Draft202012Validator(load_schema(schema_name))
    problems = []
    for error in sorted(validator.iter_errors(manifest), key=lambda e: list(e.absolute_path)):
        where = "/".join(str(p) for p in error.absolute_path) or "<top level>"
        message = error.message
        if error.validator == "pattern" and "description" in error.schema:
            message = f"{error.instance!r} breaks the rule: {error.schema['description']}"
        problems.append(f"{where}: {message}")
    return problems
