"""``graspdata check RELEASE``: one runner for every release kind.

The runner reads ``manifest.json``, finds the release's kind
(:mod:`graspdata.release.kinds`) and runs, in this order: the kind's manifest rules,
the manifest's identity (its config hash, its folder), safe paths, every listed file
present with its size and sha256, nothing unlisted, every file of a kind the release
holds, the checksums inside the data files, then the kind's content checks. When
something a check needs is broken (no manifest, an unreadable table) the check is marked
skipped with the reason instead of crashing, and the broken input is itself reported.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from graspdata.atomic import sha256_json
from graspdata.checks.files import check_listed_files, check_paths
from graspdata.checks.report import CheckReport
from graspdata.release.integrity import parquet_columns_without_crc, zarr_array_lacks_crc
from graspdata.release.kinds import KIND_MODULES, ReleaseKind, get_kind, kind_name
from graspdata.release.layout import MANIFEST

INTEGRITY_CHECKS: tuple[tuple[str, str], ...] = (
    ("manifest-schema", "manifest.json obeys schemas/{schema}.schema.json"),
    (
        "manifest-identity",
        "pipeline_config_sha256 is the sha256 of pipeline_config; a folder named by a "
        "version holds that version",
    ),
    ("manifest-paths", "manifest paths are relative and stay inside the release"),
    ("files-present", "every file the manifest lists exists"),
    ("file-hashes", "file sizes and sha256 equal the manifest"),
    ("unlisted-files", "every file of the release is listed in the manifest; no symlinks"),
    (
        "file-kinds",
        "every file, listed or not, is one the kind's writer puts in a release (its names and "
        "patterns; a hand folder's MJCF, what it loads, and mesh, texture, JSON and text "
        "files); nothing pickle-like",
    ),
    (
        "checksums",
        "from the format that puts them there, every Parquet table has CRC32 page checksums "
        "and every Zarr array a crc32c codec",
    ),
)


def kind_checks(kind: ReleaseKind) -> tuple[tuple[str, str], ...]:
    """Every check a release of ``kind`` gets, in report order."""
    integrity = tuple((n, d.format(schema=kind.schema)) for n, d in INTEGRITY_CHECKS)
    return integrity + kind.content_checks


def _read(root: Path) -> tuple[Any, str | None]:
    """The parsed manifest, or None and why."""
    try:
        return json.loads((root / MANIFEST).read_text()), None
    except FileNotFoundError:
        return None, "missing"
    except (ValueError, RecursionError) as error:  # not JSON, or nested beyond reason
        return None, f"not valid JSON ({type(error).__name__}: {str(error)[:200]})"
    except OSError as error:
        return None, f"cannot be read ({error})"


def check_identity(root: Path, manifest: dict[str, Any], report: CheckReport) -> None:
    """The manifest's provenance hash and its place, for every release kind.

    ``pipeline_config_sha256`` is recomputed as the writers compute it
    (:func:`graspdata.atomic.sha256_json`). Publishing puts a release at
    ``RELEASES/<name>/<version>``, where readers and republishing look it up, so a folder
    named by a semantic version must hold that version. Its parent's name is not held to the
    release name: a copy kept as ``datasets/quickstart-v1/1.0.0`` is a good copy, and a
    copy under a folder not named by a version (``/tmp/mine``) is not held to its place.
    """
    config, claimed = manifest.get("pipeline_config"), manifest.get("pipeline_config_sha256")
    if isinstance(config, dict) and isinstance(claimed, str):
        actual = sha256_json(config)
        if actual != claimed:
            report.add(
                "manifest-identity",
                MANIFEST,
                f"pipeline_config_sha256 {claimed[:12]}… is not the sha256 of pipeline_config "
                f"({actual[:12]}…, canonical JSON)",
            )
    folder = root.resolve()
    if not re.fullmatch(r"\d+\.\d+\.\d+", folder.name):  # 1.0.0-backup: a copy's name
        return
    if manifest.get("version") != folder.name:
        report.add(
            "manifest-identity",
            MANIFEST,
            f"version {manifest.get('version')!r}, but the release folder is {folder.name}",
        )


def _version(text: str) -> tuple[int, ...] | None:
    match = re.match(r"^(\d+)\.(\d+)\.(\d+)", text)
    return tuple(int(part) for part in match.groups()) if match else None


def check_checksums(
    root: Path, manifest: dict[str, Any], kind: ReleaseKind, safe: set[str], report: CheckReport
) -> None:
    """A release of a format that carries checksums (``kind.checksums_since``) has them in
    every listed Parquet table (its pages' CRC32) and Zarr array (a crc32c codec): a file
    rewritten without them reads, but a flipped bit in it reaches a trainer as a value."""
    version = _version(str(manifest.get("format_version", "")))
    since = _version(kind.checksums_since or "")
    if version is None or since is None or version < since:
        return
    for relpath in sorted(safe):
        path = root / relpath
        if not path.is_file() or path.is_symlink():
            continue  # reported by files-present and unlisted-files
        if relpath.endswith(".parquet"):
            try:
                missing = parquet_columns_without_crc(path)
            except (OSError, ValueError):  # unreadable: file-hashes and table-schemas say so
                continue
            if missing:
                columns = list(missing)
                groups = sorted({g for found in missing.values() for g in found})
                message = (
                    f"Parquet pages without CRC32 checksums (columns {columns[:3]}"
                    f"{'…' if len(columns) > 3 else ''}; row groups {groups[:5]}"
                    f"{'…' if len(groups) > 5 else ''}); format {manifest['format_version']} "
                    "writes them "
                    "(graspdata.release.integrity.PARQUET_WRITE)"
                )
                report.add("checksums", relpath, message)
        elif path.name == "zarr.json" and any(p.endswith(".zarr") for p in Path(relpath).parts):
            try:
                metadata = json.loads(path.read_text())
            except (OSError, ValueError):  # unreadable: file-hashes and clouds say so
                continue
            if zarr_array_lacks_crc(metadata):
                message = (
                    f"Zarr array without the crc32c codec; format {manifest['format_version']} "
                    "writes it after Blosc (graspdata.release.integrity.zarr_chunk_codecs)"
                )
                report.add("checksums", relpath, message)


def check_file_kinds(
    root: Path, manifest: dict[str, Any], kind: ReleaseKind, safe: set[str], report: CheckReport
) -> None:
    """Every listed file (with a safe path) and every file present is of a kind a release
    of ``kind`` holds (``kind.release_files``): a file of no such kind is named, whether its
    hash is listed (then no other check reads it) or not (``unlisted-files`` names it too)."""
    if kind.release_files is None:
        report.skip("file-kinds", f"the {kind.name} kind names no file kinds")
        return
    allowed = kind.release_files(root, manifest)
    present = {
        (Path(folder) / name).relative_to(root).as_posix()
        for folder, _, names in os.walk(root)
        for name in names
    }
    for relpath in sorted((safe | present) - {MANIFEST}):
        problem = allowed.problem(relpath)
        if problem is not None:
            report.add("file-kinds", relpath, problem)


def check_release(path: Path) -> CheckReport:
    """Run every check of its kind on the release folder ``path``."""
    root = Path(path)
    manifest, unreadable = _read(root) if root.is_dir() else (None, None)
    name = kind_name(manifest)
    kind = get_kind(name if name in KIND_MODULES else "grasps")
    report = CheckReport(root, kind_checks(kind))
    if not root.is_dir():
        report.add("files-present", str(root), "not a release folder")
        return report
    if unreadable is None and not isinstance(manifest, dict):
        unreadable = "not a JSON object"
    elif unreadable is None and name not in KIND_MODULES:
        known = ", ".join(KIND_MODULES)
        unreadable = f"names no known release kind (kind {name!r}; known: {known})"
    if unreadable is not None:
        report.add("manifest-schema", MANIFEST, unreadable)
        for check, _ in report.checks[1:]:
            report.skip(check, "manifest.json is missing, not a JSON object or of no known kind")
        return report
    version = str(manifest.get("format_version", ""))
    major = version.split(".")[0]
    if major.isdigit() and int(major) not in kind.readable_majors:
        readable = ", ".join(f"{m}.x" for m in kind.readable_majors)
        report.add(
            "manifest-schema",
            MANIFEST,
            f"format_version {version} of a {kind.name} release "
            f"cannot be read by this graspdata (reads {readable})",
        )
    for problem in kind.manifest_problems(manifest):
        report.add("manifest-schema", MANIFEST, problem)
    with report.guard("manifest-identity", MANIFEST):
        check_identity(root, manifest, report)
    safe: set[str] = set()
    with report.guard("manifest-paths", MANIFEST):
        safe = check_paths(root, manifest, report)
    with report.guard("file-hashes", MANIFEST):
        check_listed_files(root, manifest, safe, report)
    with report.guard("file-kinds", MANIFEST):
        check_file_kinds(root, manifest, kind, safe, report)
    with report.guard("checksums", MANIFEST):
        check_checksums(root, manifest, kind, safe, report)
    kind.check_content(root, manifest, report)
    return report
