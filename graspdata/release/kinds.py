"""Release kinds as plug-ins: what a kind supplies, and the registry that finds it.

Every release kind (grasps, visual-tactile trials, Cornell benchmarks) is published by
one path (:func:`graspdata.release.publish.publish_release`: staging folder, build, full
check, atomic rename, identical-republish rule, data card copy) and checked by one
runner (:func:`graspdata.checks.runner.check_release`: manifest rules, safe paths,
hashes, unlisted files, the error guard, the report). A kind supplies only its build
step and a :class:`ReleaseKind`: its manifest rules and its content checks.

Every manifest names its kind and format version the same way: ``"kind"`` and
``"format_version"`` (a grasp manifest of format 2.x, written before kinds were named,
is read as ``"grasps"``). Adding a kind means one module defining ``RELEASE_KIND`` plus
one line in ``KIND_MODULES``; the registry imports a kind's module only when a release
of that kind is checked, so no floor imports a higher one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from graspdata.checks.report import CheckReport
    from graspdata.release.file_kinds import ReleaseFiles

# kind -> the module whose ``RELEASE_KIND`` describes it
KIND_MODULES: dict[str, str] = {
    "grasps": "graspdata.checks.grasp_release",
    "visual-tactile": "graspdata.tactile.checks",
    "cornell-benchmarks": "graspdata.cornell.checks",
}
LEGACY_KIND = "grasps"  # format 2.x manifests carry no kind


@dataclass(frozen=True)
class ReleaseKind:
    """One kind's plug-in for the shared check runner.

    ``manifest_problems`` lists every way a parsed ``manifest.json`` breaks the kind's
    manifest rules (``schema`` names the published JSON Schema); ``check_content`` runs
    the kind's content checks (``content_checks``: name, description) into the report,
    after the runner has checked the manifest, its paths and the listed files. From format
    ``checksums_since`` on, every Parquet page and Zarr chunk of the kind carries a checksum.
    ``release_files`` gives, from the release folder and its parsed manifest, the files a
    release of the kind may hold (:mod:`graspdata.release.file_kinds`).
    """

    name: str
    format_version: str
    schema: str
    content_checks: tuple[tuple[str, str], ...]
    manifest_problems: Callable[[dict[str, Any]], list[str]]
    check_content: Callable[[Path, dict[str, Any], CheckReport], None]
    readable_majors: tuple[int, ...] = ()  # default: the major of ``format_version``
    # the first format whose data files carry checksums (graspdata.release.integrity)
    checksums_since: str | None = None
    release_files: Callable[[Path, dict[str, Any]], ReleaseFiles] | None = None

    def __post_init__(self) -> None:
        if not self.readable_majors:
            object.__setattr__(self, "readable_majors", (int(self.format_version.split(".")[0]),))


def kind_name(manifest: Any) -> str | None:
    """The kind a parsed manifest names (format 2.x grasp manifests name none)."""
    if not isinstance(manifest, dict):
        return None
    if "kind" in manifest:
        return manifest["kind"] if isinstance(manifest["kind"], str) else None
    if str(manifest.get("format_version", "")).startswith("2."):
        return LEGACY_KIND
    return None


def get_kind(name: str) -> ReleaseKind:
    """The plug-in of kind ``name``; KeyError naming the known kinds otherwise."""
    if name not in KIND_MODULES:
        raise KeyError(f"unknown release kind {name!r}; known kinds: {', '.join(KIND_MODULES)}")
    kind = importlib.import_module(KIND_MODULES[name]).RELEASE_KIND
    assert kind.name == name, f"{KIND_MODULES[name]}.RELEASE_KIND is {kind.name!r}, not {name!r}"
    return kind
