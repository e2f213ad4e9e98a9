"""``graspdata check RELEASE``: every check of a published release, in one report.

Checks run in dependency order; when something a check needs is broken (no manifest,
an unreadable table) the check is marked skipped with the reason instead of crashing,
and the broken input is itself reported. A check that meets input it cannot parse
reports that as a problem of its own, naming the file.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.checks import assets, files, grasps
from graspdata.checks.columns import arrow_schema_problems
from graspdata.checks.report import CheckReport
from graspdata.release import layout
from graspdata.release.trials import trial_params_problems
from graspdata.schemas import table_problems
from graspdata.tactile.layout import KIND as TACTILE_KIND

CHECKS: tuple[tuple[str, str], ...] = (
    ("manifest-schema", "manifest.json obeys schemas/manifest.schema.json"),
    ("manifest-paths", "manifest paths are relative and stay inside the release"),
    ("files-present", "every file the manifest lists exists"),
    ("file-hashes", "file sizes and sha256 equal the manifest"),
    ("unlisted-files", "every file of the release is listed in the manifest"),
    ("table-schemas", "objects.parquet and grasps/part-*.parquet obey their schemas"),
    ("outcomes", "success, failure_reason and the measured columns agree"),
    ("counts", "object and grasp counts equal the manifest and objects.parquet"),
    ("split-ratios", "per-object split sizes follow the largest-remainder rule"),
    ("split-unique", "no grasp appears twice, in particular not in two splits"),
    ("grasp-objects", "every grasp's object is in objects.parquet and kept"),
    ("experience-order", "the experience order is exactly the kept objects, indexed 0..n-1"),
    ("grasp-order", "grasps sorted by experience, split, candidate; row group per object, split"),
    ("quaternions", "wrist quaternions have unit norm"),
    ("joint-limits", "joint angles have the hand's length and lie inside its limits"),
    ("joint-couplings", "coupled joints follow their leaders (J3 = J2)"),
    ("finite-values", "no NaN or Inf in the tables and clouds"),
    ("hand", "grasps name the manifest's hand, fingers, MuJoCo and trial parameters"),
    ("clouds", "clouds.zarr arrays, shapes, chunks and object rows"),
    ("assets", "meshes, hulls, MJCFs and the hand model needed to re-simulate"),
    ("data-card", "data_card.md has front matter, the datasheet sections and its plots"),
)


# Checks that run file by file on the grasp parts (the others join all parts).
_PER_PART_CHECKS = (
    "outcomes",
    "quaternions",
    "joint-limits",
    "joint-couplings",
    "finite-values",
    "hand",
)


@contextlib.contextmanager
def _guard(report: CheckReport, check: str, file: str) -> Iterator[None]:
    """Turn a crash on malformed input into a problem naming the file."""
    try:
        yield
    except Exception as error:  # noqa: BLE001 - the checker must survive any corrupt input
        message = f"cannot be checked: {type(error).__name__}: {str(error).splitlines()[0]}"
        report.add(check, file, message if str(error) else type(error).__name__)


def _read_objects(root: Path, report: CheckReport) -> dict[str, dict[str, Any]] | None:
    """objects.parquet rows by object_id, in file order; None when unusable."""
    path = root / layout.OBJECTS_TABLE
    if not path.is_file():
        return None
    table = pq.read_table(path)
    problems = arrow_schema_problems(table.schema, layout.OBJECTS_SCHEMA)
    if not problems:
        problems = table_problems(table, layout.OBJECTS_SCHEMA)
    for problem in problems:
        report.add("table-schemas", layout.OBJECTS_TABLE, problem)
    if arrow_schema_problems(table.schema, layout.OBJECTS_SCHEMA):
        return None
    return {row["object_id"]: row for row in table.to_pylist()}


def _check_experience_order(
    manifest: dict[str, Any], objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    order = manifest["experience_order"]
    file = layout.OBJECTS_TABLE
    kept = [oid for oid, row in objects.items() if row["kept"]]
    for oid in sorted(set(kept) - set(order)):
        report.add("experience-order", file, "kept but not in the experience order", oid)
    for oid in sorted(set(order) - set(kept)):
        reason = "not in objects.parquet" if oid not in objects else "dropped"
        report.add(
            "experience-order", "manifest.json", f"in the experience order but {reason}", oid
        )
    for oid, row in objects.items():
        index = row["experience_index"]
        if row["kept"] and (index is None or index >= len(order) or order[index] != oid):
            where = "missing" if index is None else index
            message = f"experience_index {where}, manifest experience_order says "
            message += str(order.index(oid)) if oid in order else "nothing"
            report.add("experience-order", file, message, oid)
        elif not row["kept"] and index is not None:
            report.add("experience-order", file, "dropped object has an experience_index", oid)
    if list(objects)[: len(kept)] != order:
        report.add(
            "experience-order", file, "rows do not start with the kept objects in experience order"
        )


def _check_part(
    root: Path,
    part: str,
    index: int,
    manifest: dict[str, Any],
    keys: grasps.GraspKeys,
    report: CheckReport,
) -> bool:
    """Every per-file check of one part; False when its schema is too broken to go on."""
    pf = pq.ParquetFile(root / part)
    if not grasps.check_part_schema(pf, part, report):
        return False
    table = pf.read()
    grasps.check_rules(table, part, report)
    grasps.check_outcomes(table, part, manifest["split"]["include_failures"], report)
    grasps.check_quaternions(table, part, report)
    grasps.check_joints(table, part, manifest["hand"], report)
    grasps.check_finite(table, part, report)
    grasps.check_hand_columns(table, part, manifest, report)
    keys.add(table, index, grasps.row_group_of_rows(pf))
    return True


def _check_grasp_parts(
    root: Path,
    manifest: dict[str, Any],
    objects: dict[str, dict[str, Any]] | None,
    report: CheckReport,
) -> None:
    parts = list(manifest["layout"]["grasps"])
    on_disk = sorted(p.relative_to(root).as_posix() for p in (root / layout.GRASPS_DIR).glob("*"))
    for extra in sorted(set(on_disk) - set(parts)):
        report.add("counts", extra, "grasp file not in manifest layout.grasps")
    keys = grasps.GraspKeys()
    readable = True
    for index, part in enumerate(parts):
        checked = False
        if (root / part).is_file():
            with _guard(report, "table-schemas", part):
                checked = _check_part(root, part, index, manifest, keys, report)
        if not checked:
            for check in _PER_PART_CHECKS:
                report.skip(check, f"{part} is missing or unreadable")
        readable = readable and checked
    if not readable:
        for check in ("counts", "split-ratios", "grasp-order"):
            report.skip(check, "a grasp part file is missing or unreadable")
    key_table = keys.table()
    with _guard(report, "split-unique", layout.GRASPS_DIR):
        grasps.check_unique(key_table, parts, report)
    if objects is None:
        for check in ("counts", "split-ratios", "grasp-objects", "grasp-order"):
            report.skip(check, "objects.parquet is missing or unreadable")
        return
    with _guard(report, "grasp-objects", layout.GRASPS_DIR):
        grasps.check_objects_kept(key_table, objects, parts, report)
    if readable:
        with _guard(report, "counts", layout.GRASPS_DIR):
            grasps.check_counts_and_splits(key_table, objects, manifest, report)
        with _guard(report, "grasp-order", layout.GRASPS_DIR):
            grasps.check_order(key_table, objects, parts, report)


def _check_object_counts(
    manifest: dict[str, Any], objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    counts = manifest["counts"]
    kept = sum(1 for r in objects.values() if r["kept"])
    actual = {"objects_total": len(objects), "objects_kept": kept}
    actual["objects_dropped"] = len(objects) - kept
    for key, value in actual.items():
        if counts[key] != value:
            report.add(
                "counts",
                "manifest.json",
                f"counts.{key} = {counts[key]}, objects.parquet has {value}",
            )
    for reason, number in counts["drop_reasons"].items():
        found = sum(1 for r in objects.values() if r["drop_reason"] == reason)
        if found != number:
            message = f"counts.drop_reasons.{reason} = {number}, objects.parquet has {found}"
            report.add("counts", "manifest.json", message)


def _check_trial_params(root: Path, manifest: dict[str, Any], report: CheckReport) -> None:
    """The shipped trial settings are intact and are the ones the grasps name."""
    relpath = manifest["simulation"]["trial_params"]
    payload = json.loads((root / relpath).read_text())
    for problem in trial_params_problems(payload):
        report.add("hand", relpath, problem)
    if (
        isinstance(payload, dict)
        and payload.get("params_sha256") != manifest["simulation"]["params_sha256"]
    ):
        report.add("hand", relpath, "params_sha256 != manifest simulation.params_sha256")


def _release_kind(root: Path) -> str | None:
    """The manifest's ``kind`` (None for grasp releases, whose manifests have none)."""
    try:
        manifest = json.loads((root / layout.MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return manifest.get("kind") if isinstance(manifest, dict) else None


def check_release(path: Path) -> CheckReport:
    """Run every check on the release folder ``path`` (a visual-tactile release gets its own)."""
    root = Path(path)
    if _release_kind(root) == TACTILE_KIND:
        from graspdata.tactile.checks import check_tactile_release

        return check_tactile_release(root)
    report = CheckReport(root, CHECKS)
    if not root.is_dir():
        report.add("files-present", str(root), "not a release folder")
        return report
    manifest = files.read_manifest(root, report)
    if manifest is None:
        for name, _ in CHECKS[1:]:
            report.skip(name, "manifest.json is missing or not a JSON object")
        return report
    # A manifest that breaks its schema is still used as far as it goes: every check
    # runs guarded, so one bad entry does not hide the release's other problems.
    safe: set[str] = set()
    with _guard(report, "manifest-paths", layout.MANIFEST):
        safe = files.check_paths(root, manifest, report)
    with _guard(report, "file-hashes", layout.MANIFEST):
        files.check_listed_files(root, manifest, safe, report)
    objects = None
    with _guard(report, "table-schemas", layout.OBJECTS_TABLE):
        objects = _read_objects(root, report)
    if objects is None:
        for check in ("experience-order", "clouds", "assets"):
            report.skip(check, "objects.parquet is missing or unreadable")
    else:
        with _guard(report, "counts", layout.OBJECTS_TABLE):
            _check_object_counts(manifest, objects, report)
        with _guard(report, "experience-order", layout.OBJECTS_TABLE):
            _check_experience_order(manifest, objects, report)
        rows = {oid: i for i, oid in enumerate(objects)}
        with _guard(report, "clouds", layout.CLOUDS):
            assets.check_clouds(root, manifest, rows, report)
        with _guard(report, "assets", layout.MESHES_DIR):
            assets.check_assets(root, manifest, objects, report)
    with _guard(report, "table-schemas", layout.GRASPS_DIR):
        _check_grasp_parts(root, manifest, objects, report)
    with _guard(report, "hand", layout.TRIAL_PARAMS):
        _check_trial_params(root, manifest, report)
    with _guard(report, "data-card", layout.DATA_CARD):
        assets.check_data_card(root, report)
    return report
