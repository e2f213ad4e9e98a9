"""Safe paths inside a release: what a reader may open, and every path a manifest names.

Shared by the readers (the stream, the tactile stream) and the checks; it imports no
check module, so what a trainer imports stays light.
"""

from __future__ import annotations

from pathlib import Path, PurePosixPath
from typing import Any

__all__ = ["listed_file_problem", "manifest_paths", "path_problem", "release_containing"]


def path_problem(root: Path, relpath: str) -> str | None:
    """Why ``relpath`` is not a safe release-relative path, or None when it is."""
    if not relpath:
        return "empty path"
    if "\\" in relpath:
        return f"path {relpath!r} contains a backslash"
    if relpath.startswith("/") or PurePosixPath(relpath).is_absolute():
        return f"path {relpath!r} is absolute"
    parts = relpath.split("/")
    if any(part in ("", ".", "..") for part in parts):
        return f"path {relpath!r} has an empty, '.' or '..' segment (must stay inside the release)"
    resolved = (root / relpath).resolve()
    if not resolved.is_relative_to(root.resolve()):
        return f"path {relpath!r} resolves outside the release (through a link)"
    return None


def listed_file_problem(
    root: Path, relpath: str, size_bytes: int, sha256: str | None = None
) -> str | None:
    """Why a file the manifest lists is not as listed (missing, another size, another
    sha256 when ``sha256`` is given), or None: what a reader verifies before it reads."""
    path = root / relpath
    if not path.is_file():
        return f"{path}: listed in manifest.json but missing"
    if path.stat().st_size != size_bytes:
        return f"{path}: {path.stat().st_size} bytes, manifest.json says {size_bytes}"
    if sha256 is not None:
        from graspdata.atomic import sha256_file

        if sha256_file(path) != sha256:
            return f"{path}: sha256 differs from manifest.json"
    return None


def manifest_paths(manifest: dict[str, Any]) -> list[tuple[str, str]]:
    """Every path the manifest names, as (where in the manifest, path).

    Tolerates any shape (a section that is null, a list where a mapping belongs): a
    malformed manifest is reported by its schema check, and its paths are still checked
    as far as they can be found.
    """
    files = manifest.get("files")
    named: list[tuple[str, Any]] = (
        [(f"files[{p!r}]", p) for p in files] if isinstance(files, dict) else []
    )
    layout = manifest.get("layout")
    for key, value in layout.items() if isinstance(layout, dict) else ():
        for path in value if isinstance(value, list) else [value]:
            named.append((f"layout.{key}", path))
    for section, key in (
        ("hand", "mjcf"),
        ("hand", "tactile_mjcf"),
        ("simulation", "trial_params"),
    ):
        block = manifest.get(section)
        if isinstance(block, dict) and key in block:
            named.append((f"{section}.{key}", block[key]))
    return [(where, p) for where, p in named if isinstance(p, str)]


def release_containing(path: Path) -> Path | None:
    """The release folder that ``path`` is in or is (a folder whose ``manifest.json`` names
    a ``format_version``), or None: commands that write refuse such a path, since a
    published release never changes."""
    import json

    here = Path(path).resolve()
    for folder in (here, *here.parents):
        manifest = folder / "manifest.json"
        if not manifest.is_file():
            continue
        try:
            data = json.loads(manifest.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and "format_version" in data:
            return folder
    return None
