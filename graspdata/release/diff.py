"""``graspdata diff A B``: what changed between two releases.

Compared: manifest fields (the pipeline config key by key), objects (added, removed,
changed columns), the experience order, grasps by ``grasp_id`` (added, removed and,
per column, how many changed, including split moves) and files by hash. Grasps are
compared object by object through the row group each object occupies, so memory stays
bounded by the largest object.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from graspdata.release import layout
from graspdata.release.reader import Release, open_release

_EXAMPLES = 5


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict) and value:
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(_flatten(item, f"{prefix}.{key}" if prefix else str(key)))
        return out
    return {prefix: value}


@dataclass
class ReleaseDiff:
    """Differences from release ``a`` to release ``b``."""

    a: str
    b: str
    manifest: list[tuple[str, Any, Any]] = field(default_factory=list)
    objects_added: list[str] = field(default_factory=list)
    objects_removed: list[str] = field(default_factory=list)
    objects_changed: dict[str, list[str]] = field(default_factory=dict)
    experience_order_changed: bool = False
    grasps_added: int = 0
    grasps_removed: int = 0
    grasps_changed: Counter[str] = field(default_factory=Counter)
    grasp_examples: dict[str, list[str]] = field(default_factory=dict)
    files_added: list[str] = field(default_factory=list)
    files_removed: list[str] = field(default_factory=list)
    files_changed: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        return not (
            self.manifest
            or self.objects_added
            or self.objects_removed
            or self.objects_changed
            or self.experience_order_changed
            or self.grasps_added
            or self.grasps_removed
            or self.grasps_changed
            or self.files_added
            or self.files_removed
            or self.files_changed
        )

    def _example(self, kind: str, grasp_ids: list[str]) -> None:
        shown = self.grasp_examples.setdefault(kind, [])
        shown.extend(grasp_ids[: _EXAMPLES - len(shown)])

    def lines(self) -> list[str]:
        """Human-readable summary, one topic per line."""
        if self.identical:
            return [f"{self.a} and {self.b} are identical"]
        out = [f"--- {self.a}", f"+++ {self.b}"]
        out += [
            f"manifest {key}: {json.dumps(x)} -> {json.dumps(y)}" for key, x, y in self.manifest
        ]

        def listed(ids: list[str]) -> str:
            return ", ".join(ids[:_EXAMPLES]) + (" …" if len(ids) > _EXAMPLES else "")

        if self.objects_added:
            out.append(f"objects added ({len(self.objects_added)}): {listed(self.objects_added)}")
        if self.objects_removed:
            removed = self.objects_removed
            out.append(f"objects removed ({len(removed)}): {listed(removed)}")
        for object_id, columns in self.objects_changed.items():
            out.append(f"object {object_id} changed: {', '.join(columns)}")
        if self.experience_order_changed:
            out.append("experience order changed")
        if self.grasps_added or self.grasps_removed:
            out.append(f"grasps added {self.grasps_added}, removed {self.grasps_removed}")
        for column, count in sorted(self.grasps_changed.items()):
            examples = self.grasp_examples.get(column, [])
            out.append(f"grasps with changed {column}: {count} (e.g. {listed(examples)})")
        for label, paths in (
            ("added", self.files_added),
            ("removed", self.files_removed),
            ("changed", self.files_changed),
        ):
            if paths:
                out.append(f"files {label} ({len(paths)}): {listed(paths)}")
        return out

    def to_json(self) -> dict[str, Any]:
        return {
            "a": self.a,
            "b": self.b,
            "identical": self.identical,
            "manifest": [{"key": k, "a": x, "b": y} for k, x, y in self.manifest],
            "objects": {
                "added": self.objects_added,
                "removed": self.objects_removed,
                "changed": self.objects_changed,
            },
            "experience_order_changed": self.experience_order_changed,
            "grasps": {
                "added": self.grasps_added,
                "removed": self.grasps_removed,
                "changed_by_column": dict(sorted(self.grasps_changed.items())),
                "examples": self.grasp_examples,
            },
            "files": {
                "added": self.files_added,
                "removed": self.files_removed,
                "changed": self.files_changed,
            },
        }


def _differs(a: pa.Array, b: pa.Array) -> np.ndarray:
    """Per row: do ``a`` and ``b`` hold different values (NaN equals NaN, null equals null)?"""
    null_a = np.asarray(pc.is_null(a).to_numpy(zero_copy_only=False), dtype=bool)
    null_b = np.asarray(pc.is_null(b).to_numpy(zero_copy_only=False), dtype=bool)
    differ = null_a != null_b
    both = ~null_a & ~null_b
    if pa.types.is_list(a.type) or pa.types.is_fixed_size_list(a.type):
        length_a = pc.fill_null(pc.list_value_length(a), -1).to_numpy()
        length_b = pc.fill_null(pc.list_value_length(b), -1).to_numpy()
        differ |= both & (length_a != length_b)
        same = both & (length_a == length_b)
        if same.any():
            rows = np.flatnonzero(same)
            sub_a, sub_b = a.take(pa.array(rows)), b.take(pa.array(rows))
            element = _differs(pc.list_flatten(sub_a), pc.list_flatten(sub_b))
            parents = pc.list_parent_indices(sub_a).to_numpy()
            differ[rows[np.unique(parents[element])]] = True
        return differ
    equal = np.asarray(pc.fill_null(pc.equal(a, b), False).to_numpy(zero_copy_only=False), bool)
    if pa.types.is_floating(a.type):
        nan_a = np.asarray(pc.fill_null(pc.is_nan(a), False).to_numpy(zero_copy_only=False), bool)
        nan_b = np.asarray(pc.fill_null(pc.is_nan(b), False).to_numpy(zero_copy_only=False), bool)
        equal |= nan_a & nan_b
    return differ | (both & ~equal)


def _compare_grasps(diff: ReleaseDiff, a: pa.Table, b: pa.Table) -> None:
    ids_a, ids_b = a.column("grasp_id"), b.column("grasp_id")
    in_b = np.asarray(pc.is_in(ids_a, ids_b).to_numpy(zero_copy_only=False), bool)
    in_a = np.asarray(pc.is_in(ids_b, ids_a).to_numpy(zero_copy_only=False), bool)
    diff.grasps_removed += int((~in_b).sum())
    diff.grasps_added += int((~in_a).sum())
    common_a = a.filter(pa.array(in_b)).sort_by("grasp_id")
    common_b = b.filter(pa.array(in_a)).sort_by("grasp_id")
    for name in common_a.column_names:
        if name not in common_b.column_names:
            continue
        column_a = common_a.column(name).combine_chunks()
        column_b = common_b.column(name).combine_chunks()
        if column_a.type != column_b.type:
            diff.grasps_changed[f"{name} (type)"] += common_a.num_rows
            continue
        rows = np.flatnonzero(_differs(column_a, column_b))
        if rows.size:
            diff.grasps_changed[name] += int(rows.size)
            ids = common_a.column("grasp_id")
            diff._example(name, [ids[int(i)].as_py() for i in rows[:_EXAMPLES]])


def diff_releases(a: Path, b: Path) -> ReleaseDiff:
    """Everything that differs from release ``a`` to release ``b``."""
    release_a, release_b = open_release(a), open_release(b)
    objects_a, objects_b = release_a.object_rows(), release_b.object_rows()
    diff = ReleaseDiff(str(a), str(b))
    skip = {"files", "experience_order"}
    flat_a = _flatten(release_a.manifest.model_dump(mode="json", exclude=skip, exclude_none=True))
    flat_b = _flatten(release_b.manifest.model_dump(mode="json", exclude=skip, exclude_none=True))
    for key in sorted(set(flat_a) | set(flat_b)):
        if flat_a.get(key) != flat_b.get(key):
            diff.manifest.append((key, flat_a.get(key), flat_b.get(key)))
    order_a, order_b = release_a.manifest.experience_order, release_b.manifest.experience_order
    diff.experience_order_changed = order_a != order_b
    diff.objects_added = [o for o in objects_b if o not in objects_a]
    diff.objects_removed = [o for o in objects_a if o not in objects_b]
    location = {"experience_index", "grasps_file", *layout.ROW_GROUP_COLUMNS.values()}
    for object_id, row_a in objects_a.items():
        row_b = objects_b.get(object_id)
        if row_b is not None:
            changed = [k for k in row_a if k not in location and row_a[k] != row_b.get(k)]
            if changed:
                diff.objects_changed[object_id] = changed
    for object_id in sorted(set(objects_a) | set(objects_b)):
        row_a, row_b = objects_a.get(object_id), objects_b.get(object_id)
        grasps_a = _object_grasps(release_a, row_a)
        grasps_b = _object_grasps(release_b, row_b)
        if grasps_a is None and grasps_b is None:
            continue
        if grasps_a is None:
            grasps_a = grasps_b.schema.empty_table()
        if grasps_b is None:
            grasps_b = grasps_a.schema.empty_table()
        _compare_grasps(diff, grasps_a, grasps_b)
    files_a, files_b = release_a.manifest.files, release_b.manifest.files
    diff.files_added = sorted(set(files_b) - set(files_a))
    diff.files_removed = sorted(set(files_a) - set(files_b))
    diff.files_changed = sorted(
        p for p in set(files_a) & set(files_b) if files_a[p].sha256 != files_b[p].sha256
    )
    return diff


def _object_grasps(release: Release, record: dict[str, Any] | None) -> pa.Table | None:
    """A kept object's grasps, all splits (None for an absent or dropped object)."""
    if record is None or not record["kept"]:
        return None
    return release.experience(record["object_id"]).read_grasps()
