"""Integrity checks: the manifest and the files it lists.

A release is trusted only as far as its manifest: schema-valid, every path relative
and inside the release, every listed file present with the listed size and sha256,
and no file that the manifest does not list.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from graspdata.atomic import sha256_file
from graspdata.checks.report import CheckReport
from graspdata.release.layout import MANIFEST
from graspdata.release.manifest import release_symlinks
from graspdata.release.paths import manifest_paths, path_problem


def check_paths(root: Path, manifest: dict[str, Any], report: CheckReport) -> set[str]:
    """Report unsafe manifest paths; return the listed files whose paths are safe."""
    unsafe = set()
    for where, relpath in manifest_paths(manifest):
        problem = path_problem(root, relpath)
        if problem:
            report.add("manifest-paths", MANIFEST, f"{where}: {problem}")
            unsafe.add(relpath)
    files = manifest.get("files")
    return {p for p in files if p not in unsafe} if isinstance(files, dict) else set()


def check_listed_files(
    root: Path, manifest: dict[str, Any], safe: set[str], report: CheckReport
) -> None:
    """Listed files exist with the listed size and sha256; nothing else is there."""
    files = manifest.get("files") if isinstance(manifest.get("files"), dict) else {}
    for relpath in sorted(safe):
        entry = files[relpath] if isinstance(files[relpath], dict) else {}
        path = root / relpath
        if not path.is_file():
            report.add("files-present", relpath, "listed in manifest.json but missing")
            continue
        size = path.stat().st_size
        if size != entry.get("bytes"):
            report.add(
                "file-hashes", relpath, f"{size} bytes, manifest.json says {entry.get('bytes')}"
            )
        digest = sha256_file(path)
        if digest != entry.get("sha256"):
            report.add(
                "file-hashes",
                relpath,
                f"sha256 {digest[:12]}… != manifest.json {str(entry.get('sha256'))[:12]}…",
            )
    links = set(release_symlinks(root))
    for relpath in sorted(links):
        target = os.readlink(root / relpath)
        report.add(
            "unlisted-files",
            relpath,
            f"a symlink (to {target}): a release holds plain files and folders only",
        )
    for folder, _, names in os.walk(root):
        for name in sorted(names):
            relpath = (Path(folder) / name).relative_to(root).as_posix()
            if relpath != MANIFEST and relpath not in files and relpath not in links:
                report.add("unlisted-files", relpath, "present but not listed in manifest.json")
