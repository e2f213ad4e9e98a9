"""Checks of the grasp part files: row rules, outcomes, poses, joints, order and counts.

Per part file, the heavy value checks run on the columns directly (quaternion norms,
joint limits, couplings, NaN/Inf). The key columns of all parts are then joined for
the checks that span files: uniqueness, splits, counts, order and row-group alignment.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.checks.columns import arrow_schema_problems, flags, rule_violations
from graspdata.checks.report import CheckReport
from graspdata.release.layout import GRASPS_SCHEMA, ROW_GROUP_COLUMNS, SPLITS
from graspdata.release.manifest_model import GraspManifest, Hand
from graspdata.release.split import assign_splits, expected_counts, ratio_fractions, split_counts
from graspdata.release.trials import expected_grasp_ids
from graspdata.trial_params import SimParams

QUATERNION_NORM_TOLERANCE = 1e-4
# Settled angles come from a soft-constrained simulation: |J3 - J2| <= 0.0023 rad and
# small limit overshoots were measured (mujoco-grasp-trial-notes); 0.01 rad is ~0.6°.
JOINT_LIMIT_TOLERANCE_RAD = 0.01
COUPLING_TOLERANCE_RAD = 0.01

ANGLE_COLUMNS = ("joint_angles", "pregrasp_joint_angles", "target_joint_angles")
QUATERNION_COLUMNS = ("wrist_quaternion_wxyz", "pregrasp_wrist_quaternion_wxyz")
# Present whenever the grasp settled (schemas/trials.schema.json, allOf) ...
SETTLED_COLUMNS = ("wrist_translation", "wrist_quaternion_wxyz", "joint_angles")
# ... and, on every success, also these (penetration may be off: simulate.penetration).
SUCCESS_COLUMNS = (
    "object_drift_close_m",
    "object_drift_close_rad",
    "object_drift_gravity_m",
    "object_drift_gravity_rad",
    "object_drift_shake_m",
    "object_drift_shake_rad",
    "contacts_per_finger",
    "n_contacts",
)
SETTLED_FAILURES = ("no_contact", "dropped_under_gravity", "dropped_while_shaking")
_KEY_COLUMNS = ["grasp_id", "object_id", "split", "candidate_index", "success"]
# What a candidate is: the sampled pre-grasp pose and closing target. Two rows of one
# object with the same values are one grasp twice (under two ids, possibly in two splits).
CANDIDATE_COLUMNS = (
    "pregrasp_wrist_translation",
    "pregrasp_wrist_quaternion_wxyz",
    "pregrasp_joint_angles",
    "target_joint_angles",
)
_SHOWN = 5
_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F))


def candidate_fingerprints(table: pa.Table) -> tuple[np.ndarray, np.ndarray]:
    """Two 64-bit hashes per row of the exact bytes of its candidate columns (vectorised).

    Rows whose candidate lists are null or ragged get distinct values (row-unique), so
    only rows with identical candidates share a fingerprint.
    """
    n = table.num_rows
    blocks = []
    for name in CANDIDATE_COLUMNS:
        column = table.column(name).combine_chunks()
        lengths = pc.fill_null(pc.list_value_length(column), -1).to_numpy()
        width = int(lengths[0]) if n else 0
        if n == 0 or width < 0 or (lengths != width).any():
            rows = np.arange(n, dtype=np.uint64)
            return rows, ~rows  # unusable here: reported by the schema and joint checks
        values = pc.list_flatten(column).to_numpy(zero_copy_only=False).astype(np.float64)
        blocks.append(values.reshape(n, width))
    words = np.ascontiguousarray(np.hstack(blocks)).view(np.uint64)
    hashes = []
    with np.errstate(over="ignore"):
        for mix in _MIX:
            h = np.full(n, mix, dtype=np.uint64)
            for j in range(words.shape[1]):
                h = (h ^ words[:, j]) * mix
                h ^= h >> np.uint64(29)
            hashes.append(h)
    return hashes[0], hashes[1]


@dataclass
class GraspKeys:
    """Key columns of every readable part, in layout order, with their location."""

    tables: list[pa.Table] = field(default_factory=list)

    def add(self, table: pa.Table, part: int, row_groups: np.ndarray) -> None:
        keys = table.select(_KEY_COLUMNS)
        keys = keys.append_column("part", pa.array(np.full(table.num_rows, part, np.int32)))
        keys = keys.append_column("row_group", pa.array(row_groups))
        first, second = candidate_fingerprints(table)
        keys = keys.append_column("fp1", pa.array(first))
        self.tables.append(keys.append_column("fp2", pa.array(second)))

    def table(self) -> pa.Table:
        if not self.tables:
            schema = pa.schema(
                [
                    ("grasp_id", pa.string()),
                    ("object_id", pa.string()),
                    ("split", pa.string()),
                    ("candidate_index", pa.int32()),
                    ("success", pa.bool_()),
                    ("part", pa.int32()),
                    ("row_group", pa.int32()),
                    ("fp1", pa.uint64()),
                    ("fp2", pa.uint64()),
                ]
            )
            return schema.empty_table()
        return pa.concat_tables(self.tables)


def _grasp_ids(table: pa.Table, rows: Any) -> list[str]:
    ids = table.column("grasp_id")
    return [ids[int(i)].as_py() for i in rows]


def _report_rows(
    report: CheckReport, check: str, part: str, table: pa.Table, rows: Any, message: str
) -> None:
    """One problem per shown row (grasp named), plus a count of the rest."""
    rows = np.asarray(rows)
    for grasp_id in _grasp_ids(table, rows[:_SHOWN]):
        object_id = grasp_id.rsplit("-", 1)[0] if grasp_id else None
        report.add(check, part, message, object_id=object_id, grasp_id=grasp_id)
    if rows.size > _SHOWN:
        report.add(check, part, f"{message}: {rows.size - _SHOWN} more rows")


def _matrix(column: pa.ChunkedArray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(row indices, values[rows, width]) of the non-null rows holding ``width`` values."""
    array = column.combine_chunks()
    lengths = pc.fill_null(pc.list_value_length(array), -1).to_numpy()
    rows = np.flatnonzero(lengths == width)
    chosen = array.take(pa.array(rows))
    values = pc.list_flatten(chosen).to_numpy(zero_copy_only=False).astype(np.float64)
    return rows, values.reshape(len(rows), width)


def check_part_schema(pf: pq.ParquetFile, part: str, report: CheckReport) -> bool:
    """Arrow schema of one part; False when its content cannot be checked further."""
    problems = arrow_schema_problems(pf.schema_arrow, GRASPS_SCHEMA)
    for problem in problems:
        report.add("table-schemas", part, problem)
    return not problems


def check_rules(table: pa.Table, part: str, report: CheckReport) -> None:
    """Per-property rules of ``schemas/grasps.schema.json`` (null, enum, range, pattern),
    and the grasp id is made of its object and candidate index
    (``graspdata.release.trials.read_trials`` holds the workdir to the same rule)."""
    for violation in rule_violations(table, GRASPS_SCHEMA, limit=_SHOWN):
        message = f"{violation.column} {violation.rule}"
        if violation.count > len(violation.rows):
            message += f" ({violation.count} rows)"
        _report_rows(report, "table-schemas", part, table, violation.rows[:1], message)
    expected = expected_grasp_ids(table.column("object_id"), table.column("candidate_index"))
    wrong = np.flatnonzero(flags(pc.not_equal(table.column("grasp_id"), expected)))
    if wrong.size:
        message = "grasp_id is not <object_id>-<candidate_index:06d> (the trials' rule)"
        _report_rows(report, "table-schemas", part, table, wrong, message)


def check_outcomes(table: pa.Table, part: str, include_failures: bool, report: CheckReport) -> None:
    """success <=> no failure_reason; measured columns present where the outcome implies."""
    success = flags(table.column("success"))
    reason = table.column("failure_reason")
    has_reason = flags(pc.is_valid(reason))
    bad = np.flatnonzero(success == has_reason)
    if bad.size:
        _report_rows(report, "outcomes", part, table, bad, "success and failure_reason disagree")
    if not include_failures and (~success).any():
        rows = np.flatnonzero(~success)
        message = "failed grasp in a release of successful grasps only"
        _report_rows(report, "outcomes", part, table, rows, message)
    settled_needed = success | flags(pc.is_in(reason, pa.array(SETTLED_FAILURES)))
    for columns, needed in ((SETTLED_COLUMNS, settled_needed), (SUCCESS_COLUMNS, success)):
        for name in columns:
            missing = np.flatnonzero(needed & flags(pc.is_null(table.column(name))))
            if missing.size:
                _report_rows(
                    report, "outcomes", part, table, missing, f"{name} is null for this outcome"
                )


# Drifts are stored as float32: a value at the threshold may round just past it.
DRIFT_TOLERANCE = 1e-6


def _values(table: pa.Table, name: str) -> np.ndarray:
    """A numeric column as float64, null as NaN (NaN compares False: nulls pass)."""
    column = pc.cast(table.column(name), pa.float64())
    return np.asarray(pc.fill_null(column, np.nan).to_numpy(zero_copy_only=False))


def check_measurements(
    table: pa.Table,
    part: str,
    params: SimParams,
    half_extent_m: dict[str, float],
    report: CheckReport,
) -> None:
    """A success agrees with its own measurements, by the rules of the trial that labelled it
    (``graspdata.sim.trial``, with the release's ``trial_params.json``): held under gravity
    and through the shake (drifts within ``drop_translation_m`` / ``drop_rotation_rad``),
    touching the object (a contact, or closing moved it by ``no_contact_drift_m/rad``);
    ``n_contacts`` counts every finger's contacts (and the palm's); no penetration deeper
    than half the object's largest extent (no point is farther inside it)."""
    success = flags(table.column("success"))
    limits = (("m", params.drop_translation_m), ("rad", params.drop_rotation_rad))
    for phase in ("gravity", "shake"):
        for unit, limit in limits:
            name = f"object_drift_{phase}_{unit}"
            bad = np.flatnonzero(success & (_values(table, name) > limit + DRIFT_TOLERANCE))
            if bad.size:
                what = "drop_translation_m" if unit == "m" else "drop_rotation_rad"
                message = (
                    f"success with {name} above trial_params {what} {limit:g} "
                    "(the trial fails such a grasp as dropped)"
                )
                _report_rows(report, "outcomes", part, table, bad, message)
    contacts = table.column("contacts_per_finger").combine_chunks()
    valid = flags(pc.is_valid(contacts))
    per_finger = np.zeros(table.num_rows)
    if valid.any():
        sums = pc.list_flatten(contacts).to_numpy(zero_copy_only=False).astype(np.float64)
        parents = pc.list_parent_indices(contacts).to_numpy()
        per_finger = np.bincount(parents, weights=sums, minlength=table.num_rows)
    n_contacts = _values(table, "n_contacts")
    bad = np.flatnonzero(valid & (n_contacts < per_finger))
    if bad.size:
        message = "n_contacts is below the sum of contacts_per_finger (it counts them all)"
        _report_rows(report, "outcomes", part, table, bad, message)
    untouched = (
        (n_contacts == 0)
        & (per_finger == 0)
        & (_values(table, "object_drift_close_m") < params.no_contact_drift_m - DRIFT_TOLERANCE)
        & (_values(table, "object_drift_close_rad") < params.no_contact_drift_rad - DRIFT_TOLERANCE)
    )
    bad = np.flatnonzero(success & untouched)
    if bad.size:
        message = (
            "success without any contact, and closing did not move the object "
            "(trial_params no_contact_drift_m/rad): the trial labels this no_contact"
        )
        _report_rows(report, "outcomes", part, table, bad, message)
    objects = table.column("object_id")
    ids = list(half_extent_m)
    where = pc.fill_null(pc.index_in(objects, value_set=pa.array(ids, pa.string())), len(ids))
    bound = np.append(np.asarray([half_extent_m[i] for i in ids], np.float64), np.inf)
    depth = _values(table, "penetration_depth_m")
    bad = np.flatnonzero(depth > bound[where.to_numpy()] + DRIFT_TOLERANCE)
    if bad.size:
        message = "penetration_depth_m deeper than half the object's largest extent (extents_m)"
        _report_rows(report, "outcomes", part, table, bad, message)


def check_quaternions(table: pa.Table, part: str, report: CheckReport) -> None:
    for name in QUATERNION_COLUMNS:
        rows, values = _matrix(table.column(name), 4)
        norms = np.linalg.norm(values, axis=1)
        bad = rows[~(np.abs(norms - 1.0) <= QUATERNION_NORM_TOLERANCE)]
        if bad.size:
            _report_rows(
                report, "quaternions", part, table, bad, f"{name} is not a unit quaternion"
            )


def check_joints(table: pa.Table, part: str, hand: Hand, report: CheckReport) -> None:
    """Length, limits (with tolerance) and couplings of every joint-angle column."""
    names = hand.joint_names
    lower = np.asarray(hand.joint_lower_rad) - JOINT_LIMIT_TOLERANCE_RAD
    upper = np.asarray(hand.joint_upper_rad) + JOINT_LIMIT_TOLERANCE_RAD
    index = {n: i for i, n in enumerate(names)}
    for name in ANGLE_COLUMNS:
        column = table.column(name)
        lengths = pc.list_value_length(column).to_numpy(zero_copy_only=False)
        wrong = np.flatnonzero(flags(pc.is_valid(column)) & (lengths != len(names)))
        if wrong.size:
            message = f"{name} does not hold {len(names)} values (manifest hand.joint_names)"
            _report_rows(report, "joint-limits", part, table, wrong, message)
        rows, theta = _matrix(column, len(names))
        outside = (theta < lower) | (theta > upper)
        for joint in np.flatnonzero(outside.any(axis=0)):
            bad = rows[outside[:, joint]]
            message = (
                f"{name}: {names[joint]} outside [{hand.joint_lower_rad[joint]:.4g}, "
                f"{hand.joint_upper_rad[joint]:.4g}] rad"
            )
            _report_rows(report, "joint-limits", part, table, bad, message)
        for coupling in hand.couplings:
            follower, leader = index[coupling.follower], index[coupling.leader]
            error = np.abs(theta[:, follower] - coupling.ratio * theta[:, leader])
            bad = rows[~(error <= COUPLING_TOLERANCE_RAD)]
            if bad.size:
                message = (
                    f"{name}: {coupling.follower} != {coupling.ratio:g} × "
                    f"{coupling.leader} (tolerance {COUPLING_TOLERANCE_RAD} rad)"
                )
                _report_rows(report, "joint-couplings", part, table, bad, message)


def check_finite(table: pa.Table, part: str, report: CheckReport) -> None:
    for field_ in table.schema:
        data_type = field_.type
        nested = pa.types.is_list(data_type) or pa.types.is_fixed_size_list(data_type)
        leaf = data_type.value_type if nested else data_type
        if not pa.types.is_floating(leaf):
            continue
        column = table.column(field_.name).combine_chunks()
        if nested:
            valid = column.filter(pc.is_valid(column))
            values = pc.list_flatten(valid)
            bad_values = flags(pc.invert(pc.is_finite(values)))
            parents = pc.list_parent_indices(valid).to_numpy()
            valid_rows = np.flatnonzero(flags(pc.is_valid(column)))
            bad = np.unique(valid_rows[parents[bad_values]])
        else:
            bad = np.flatnonzero(flags(pc.invert(pc.is_finite(column))))
        if bad.size:
            _report_rows(report, "finite-values", part, table, bad, f"{field_.name} is NaN or Inf")


def check_hand_columns(
    table: pa.Table, part: str, manifest: GraspManifest, report: CheckReport
) -> None:
    """Grasps name the manifest's hand and trial parameters; one count per finger."""
    hand, simulation = manifest.hand, manifest.simulation
    expected = {
        "hand_name": [hand.name],
        "hand_version": [hand.version],
        "params_sha256": [simulation.params_sha256],
    }
    for column, values in expected.items():
        found = pc.unique(table.column(column)).to_pylist()
        for value in sorted(set(found) - set(values)):
            rows = np.flatnonzero(flags(pc.equal(table.column(column), value)))
            message = f"{column} {value!r} != manifest {values[0]!r}"
            _report_rows(report, "hand", part, table, rows, message)
    versions = set(simulation.mujoco_versions)
    for value in sorted(set(pc.unique(table.column("mujoco_version")).to_pylist()) - versions):
        rows = np.flatnonzero(flags(pc.equal(table.column("mujoco_version"), value)))
        message = f"mujoco_version {value!r} not in manifest simulation.mujoco_versions"
        _report_rows(report, "hand", part, table, rows, message)
    contacts = table.column("contacts_per_finger")
    lengths = pc.list_value_length(contacts).to_numpy(zero_copy_only=False)
    n_fingers = len(hand.finger_names)
    wrong = np.flatnonzero(flags(pc.is_valid(contacts)) & (lengths != n_fingers))
    if wrong.size:
        message = f"contacts_per_finger does not hold {n_fingers} counts (hand.finger_names)"
        _report_rows(report, "hand", part, table, wrong, message)


def row_group_of_rows(pf: pq.ParquetFile) -> np.ndarray:
    """Row-group index of every row of a Parquet file."""
    sizes = [pf.metadata.row_group(i).num_rows for i in range(pf.metadata.num_row_groups)]
    return np.repeat(np.arange(len(sizes), dtype=np.int32), sizes)


# --- checks across all parts -----------------------------------------------------------


def check_unique(keys: pa.Table, parts: list[str], report: CheckReport) -> None:
    """No grasp_id twice, in particular not in two splits; no candidate twice either."""
    _check_unique_candidates(keys, parts, report)
    counts = pc.value_counts(keys.column("grasp_id"))
    repeated = counts.field("values").filter(pc.greater(counts.field("counts"), 1))
    if len(repeated) == 0:
        return
    mask = pc.is_in(keys.column("grasp_id"), repeated)
    rows = keys.filter(mask).to_pylist()
    by_grasp: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        by_grasp[row["grasp_id"]].append(row)
    for grasp_id, copies in sorted(by_grasp.items()):
        splits = sorted({c["split"] for c in copies}, key=SPLITS.index)
        files = sorted({parts[c["part"]] for c in copies})
        message = (
            f"in {len(splits)} splits ({' and '.join(splits)})"
            if len(splits) > 1
            else f"appears {len(copies)} times in split {splits[0]}"
        )
        report.add("split-unique", ", ".join(files), message, copies[0]["object_id"], grasp_id)


def _check_unique_candidates(keys: pa.Table, parts: list[str], report: CheckReport) -> None:
    """Two rows of one object with the same candidate values are one grasp twice: a test
    grasp that repeats a train grasp leaks the training data into the test split."""
    groups = keys.group_by(["object_id", "fp1", "fp2"]).aggregate(
        [
            ("grasp_id", "count_distinct"),
            ("grasp_id", "list"),
            ("split", "list"),
            ("part", "list"),
        ]
    )
    # one id twice is reported below, by id
    repeated = groups.filter(pc.greater(groups.column("grasp_id_count_distinct"), 1))
    for row in repeated.slice(0, _SHOWN * 10).to_pylist():
        named = ", ".join(
            f"{g} ({s})" for g, s in zip(row["grasp_id_list"], row["split_list"], strict=True)
        )
        rank = [SPLITS.index(s) if s in SPLITS else -1 for s in row["split_list"]]
        splits = [SPLITS[r] if r >= 0 else "?" for r in sorted(set(rank))]
        where = "across splits " + " and ".join(splits) if len(splits) > 1 else "in one split"
        files = ", ".join(sorted({parts[p] for p in row["part_list"]}))
        message = f"the same candidate (pre-grasp pose and closing target) {where}: {named}"
        copy = row["grasp_id_list"][int(np.argmax(rank))]  # the one outside train, if any
        report.add("split-unique", files, message, row["object_id"], copy)


def check_split_rule(
    keys: pa.Table, manifest: GraspManifest, parts: list[str], report: CheckReport
) -> None:
    """Each grasp is in the split the release's split rule gives it
    (:func:`graspdata.release.split.assign_splits` with the manifest's seed, ratios and
    stratification), not merely a split of the right size."""
    if keys.num_rows == 0:
        return
    split = manifest.split
    fractions = ratio_fractions(split.ratios)
    ordered = keys.sort_by([("object_id", "ascending")])
    objects = ordered.column("object_id").combine_chunks()
    ends = np.flatnonzero(
        np.append(pc.not_equal(objects[1:], objects[:-1]).to_numpy(zero_copy_only=False), True)
    )
    codes = pc.fill_null(pc.index_in(ordered.column("split"), pa.array(SPLITS)), -1).to_numpy()
    candidate = ordered.column("candidate_index").to_numpy()
    success = flags(ordered.column("success"))
    ids = ordered.column("grasp_id")
    part_of = ordered.column("part").to_numpy()
    start = 0
    for end in ends + 1:
        object_id = objects[start].as_py()
        expected = assign_splits(
            candidate[start:end],
            success[start:end],
            fractions,
            split.seed,
            object_id,
            split.stratified_by_success,
        )
        wrong = np.flatnonzero(expected != codes[start:end])
        for i in wrong[:_SHOWN]:
            row = start + int(i)
            report.add(
                "split-rule",
                parts[int(part_of[row])],
                f"in split {ordered.column('split')[row].as_py()}, the split rule (seed "
                f"{split.seed}, assign_splits) puts it in {SPLITS[int(expected[i])]}",
                object_id,
                ids[row].as_py(),
            )
        if wrong.size > _SHOWN:
            report.add(
                "split-rule",
                parts[int(part_of[start])],
                f"{wrong.size - _SHOWN} more grasps not in the split the rule gives",
                object_id,
            )
        start = end


def check_objects_kept(
    keys: pa.Table, objects: dict[str, dict[str, Any]], parts: list[str], report: CheckReport
) -> None:
    for row in keys.group_by(["object_id", "part"]).aggregate([("grasp_id", "min")]).to_pylist():
        record = objects.get(row["object_id"])
        if record is None:
            message = "grasps of an object that is not in objects.parquet"
        elif not record["kept"]:
            message = f"grasps of a dropped object ({record['drop_reason']})"
        else:
            continue
        report.add(
            "grasp-objects", parts[row["part"]], message, row["object_id"], row["grasp_id_min"]
        )


def _split_table(keys: pa.Table) -> dict[str, dict[tuple[str, bool], int]]:
    grouped = keys.group_by(["object_id", "split", "success"]).aggregate([("grasp_id", "count")])
    counts: dict[str, dict[tuple[str, bool], int]] = defaultdict(dict)
    for row in grouped.to_pylist():
        counts[row["object_id"]][(row["split"], row["success"])] = row["grasp_id_count"]
    return counts


def check_counts_and_splits(
    keys: pa.Table,
    objects: dict[str, dict[str, Any]],
    manifest: GraspManifest,
    report: CheckReport,
) -> None:
    """Manifest totals, per-object split sizes and the largest-remainder rule."""
    counts = manifest.counts.model_dump()
    per_split = Counter(keys.column("split").to_pylist())
    n_success = int(pc.sum(keys.column("success")).as_py() or 0)
    actual = {
        "grasps_total": keys.num_rows,
        "grasps_success": n_success,
        "grasps_failure": keys.num_rows - n_success,
    }
    for key, value in actual.items():
        if counts[key] != value:
            report.add(
                "counts", "manifest.json", f"counts.{key} = {counts[key]}, grasps hold {value}"
            )
    for split in SPLITS:
        if counts["grasps"][split] != per_split.get(split, 0):
            report.add(
                "counts",
                "manifest.json",
                f"counts.grasps.{split} = {counts['grasps'][split]}, grasps hold "
                f"{per_split.get(split, 0)}",
            )
    split = manifest.split
    weights = [Fraction(str(getattr(split.ratios, s))) for s in SPLITS]
    fractions = [w / sum(weights) for w in weights]
    stratified = split.stratified_by_success
    table = _split_table(keys)
    for object_id, record in objects.items():
        if not record["kept"]:
            continue
        found = table.get(object_id, {})
        sizes = [sum(n for (s, _), n in found.items() if s == name) for name in SPLITS]
        recorded = [record[f"n_{name}"] for name in SPLITS]
        if sizes != recorded:
            report.add(
                "counts",
                "objects.parquet",
                f"n_train/n_val/n_test = {recorded}, grasps hold {sizes}",
                object_id,
            )
        n_s = sum(n for (_, ok), n in found.items() if ok)
        n_f = sum(n for (_, ok), n in found.items() if not ok)
        released = [("n_success", record["n_success"], n_s, "successes")]
        if split.include_failures:  # every candidate is released, as a success or a failure
            released.append(("n_candidates", record["n_candidates"], n_s + n_f, "grasps"))
        for column, recorded_n, held, what in released:
            if recorded_n != held:
                message = f"{column} = {recorded_n}, {held} {what} released"
                report.add("counts", "objects.parquet", message, object_id)
        expected = list(expected_counts(n_s, n_f, fractions, stratified))
        if sizes != expected:
            report.add(
                "split-ratios",
                "objects.parquet",
                f"split sizes {sizes} of {n_s + n_f} grasps, the largest-remainder rule gives "
                f"{expected}",
                object_id,
            )
        elif stratified:
            for ok, n in ((True, n_s), (False, n_f)):
                by_split = [found.get((name, ok), 0) for name in SPLITS]
                if by_split != list(split_counts(n, fractions)):
                    label = "successes" if ok else "failures"
                    report.add(
                        "split-ratios",
                        "objects.parquet",
                        f"{label} split {by_split} is not stratified "
                        f"({list(split_counts(n, fractions))})",
                        object_id,
                    )


def check_order(
    keys: pa.Table,
    objects: dict[str, dict[str, Any]],
    parts: list[str],
    report: CheckReport,
) -> None:
    """Rows sorted by (experience, split, candidate); one row group per object and split."""
    if keys.num_rows == 0:
        return
    ids = [oid for oid, r in objects.items() if r["experience_index"] is not None]
    positions = np.array([objects[oid]["experience_index"] for oid in ids] + [-1], np.int64)
    where = pc.index_in(keys.column("object_id"), value_set=pa.array(ids, pa.string()))
    e = positions[pc.fill_null(where, len(ids)).to_numpy()]
    split_code = pc.index_in(keys.column("split"), value_set=pa.array(SPLITS))
    s = pc.fill_null(split_code, -1).to_numpy()
    c = keys.column("candidate_index").to_numpy().astype(np.int64)
    increasing = (e[1:] > e[:-1]) | (
        (e[1:] == e[:-1]) & ((s[1:] > s[:-1]) | ((s[1:] == s[:-1]) & (c[1:] > c[:-1])))
    )
    bad = np.flatnonzero(~increasing) + 1
    ids = keys.column("grasp_id")
    part_of = keys.column("part").to_numpy()
    for i in bad[:_SHOWN]:
        report.add(
            "grasp-order",
            parts[int(part_of[i])],
            f"out of order after {ids[int(i) - 1].as_py()} (sorted by experience, split, "
            "candidate_index)",
            keys.column("object_id")[int(i)].as_py(),
            ids[int(i)].as_py(),
        )
    if bad.size > _SHOWN:
        report.add("grasp-order", "grasps", f"{bad.size - _SHOWN} more rows out of order")
    _check_row_groups(keys, objects, parts, report)


def _check_row_groups(
    keys: pa.Table,
    objects: dict[str, dict[str, Any]],
    parts: list[str],
    report: CheckReport,
) -> None:
    """One row group per (object, split), and objects.parquet points at each of them."""
    groups = keys.group_by(["part", "row_group"]).aggregate(
        [("object_id", "count_distinct"), ("split", "count_distinct")]
    )
    for row in groups.to_pylist():
        for column in ("object_id", "split"):
            if row[f"{column}_count_distinct"] != 1:
                report.add(
                    "grasp-order",
                    parts[row["part"]],
                    f"row group {row['row_group']} holds {row[f'{column}_count_distinct']} "
                    f"values of {column} (one object and one split per row group)",
                )
    located = keys.group_by(["object_id", "split", "part", "row_group"]).aggregate([])
    places: dict[str, dict[str, list[tuple[str, int]]]] = defaultdict(lambda: defaultdict(list))
    for row in located.to_pylist():
        places[row["object_id"]][row["split"]].append((parts[row["part"]], row["row_group"]))
    for object_id, by_split in sorted(places.items()):
        record = objects.get(object_id)
        for split, where in sorted(by_split.items()):
            if len(where) > 1:
                report.add(
                    "grasp-order",
                    where[0][0],
                    f"{split} grasps spread over row groups {where}",
                    object_id,
                )
                continue
            if record is None or not record["kept"] or split not in ROW_GROUP_COLUMNS:
                continue
            column = ROW_GROUP_COLUMNS[split]
            recorded = (record["grasps_file"], record.get(column))
            if recorded != where[0]:
                report.add(
                    "grasp-order",
                    "objects.parquet",
                    f"grasps_file/{column} {recorded} but the {split} grasps are in {where[0]}",
                    object_id,
                )
    for object_id, record in sorted(objects.items()):
        for split, column in ROW_GROUP_COLUMNS.items():
            if record["kept"] and record.get(column) is not None and split not in places[object_id]:
                report.add(
                    "grasp-order",
                    "objects.parquet",
                    f"{column} {record[column]} but the object has no {split} grasps",
                    object_id,
                )
