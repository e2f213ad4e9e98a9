"""The visual-tactile release kind: its manifest rules and content checks.

The shared runner (:mod:`graspdata.checks.runner`) checks the manifest, safe paths,
every listed file with its size and sha256, and nothing unlisted. The content checks are
this kind's: the trial table against
its schema, labels against the recorded sequences (a drop time is where the stored
displacement first crosses the drop threshold; slip precedes the drop), the complete
condition grid, counts, the per-object 80:20 split, the Zarr arrays' shapes, chunks and
values (joint angles inside the shipped hand's ranges, actuator forces within the force
level's limits), the assets needed to re-simulate, and the data card.
"""

from __future__ import annotations

import itertools
import json
from collections import Counter
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from graspdata.checks import card_figures
from graspdata.checks.assets import (
    check_data_card,
    check_hand_folder,
    check_object_mesh,
    check_object_model,
)
from graspdata.checks.card_figures import Stated
from graspdata.checks.grasps import COUPLING_TOLERANCE_RAD
from graspdata.checks.report import CheckReport
from graspdata.hands.spec import HandSpec, load_hand_spec
from graspdata.release.file_kinds import (
    ReleaseFiles,
    exact,
    hand_folder_loads,
    object_folder_rules,
    zarr_rules,
)
from graspdata.release.kinds import ReleaseKind
from graspdata.release.paths import path_problem
from graspdata.release.split import assign_splits, split_counts
from graspdata.schemas import table_problems
from graspdata.tactile import layout
from graspdata.tactile.conditions import object_conditions
from graspdata.tactile.manifest_model import TactileManifest, parse_tactile_manifest
from graspdata.tactile.protocol import protocol_from_overrides, tactile_params_problems
from graspdata.trial_params import ADDED_FIELDS, settings_differences

CONTENT_CHECKS: tuple[tuple[str, str], ...] = (
    ("table-schema", "trials.parquet obeys schemas/tactile-trials.schema.json"),
    ("conditions", "every object x weight x force x direction x trial once, consistent factors"),
    ("counts", "trial, object, split and label counts equal the manifest"),
    (
        "split",
        "per object, stratified by success, largest-remainder 80:20 counts; each trial in "
        "the split the seeded rule gives it",
    ),
    ("arrays", "trials.zarr arrays: names, shapes, dtypes, one chunk per trial, trial order"),
    ("finite-values", "sequences are finite; tactile forces and depth are non-negative"),
    (
        "joint-limits",
        "joint sequences lie inside the shipped hand's joint ranges (0.01 rad) and coupled "
        "joints follow their leaders",
    ),
    (
        "actuator-forces",
        "actuator forces lie within the force level's share of the shipped hand's force limits",
    ),
    ("labels", "drop times, slip onsets and outcomes agree with the recorded displacement"),
    (
        "assets",
        "meshes, MJCFs, the sensorised hand and the protocol file (the protocol and params "
        "its pipeline_config gives)",
    ),
    ("data-card", "data_card.md has front matter, the datasheet sections and its plots"),
    card_figures.CHECK,
)
_TIME_TOLERANCE_S = 1e-6

# A trial records whole trajectories, with the drives pressing fingers on the object: MuJoCo's
# soft joint limits gave way by up to 0.0058 rad (measured at twice the rated force level),
# close to the settled grasps' 0.01 rad (graspdata.checks.grasps). Five times that margin
# still refuses degrees for radians or another hand's ranges.
TRAJECTORY_JOINT_LIMIT_TOLERANCE_RAD = 0.03


def _check_conditions(
    rows: list[dict[str, Any]], manifest: TactileManifest, report: CheckReport
) -> None:
    file, c = layout.TRIALS_TABLE, manifest.conditions
    grid = set(
        itertools.product(
            manifest.objects,
            c.weight_levels,
            c.force_levels_ma,
            c.directions,
            range(c.trials_per_condition),
        )
    )
    seen: Counter[tuple[Any, ...]] = Counter()
    masses: dict[tuple[str, str], float] = {}
    for row in rows:
        key = (
            row["object_id"],
            row["weight_level"],
            row["force_level"],
            row["direction"],
            row["trial_index"],
        )
        seen[key] += 1
        if key not in grid:
            report.add(
                "conditions",
                file,
                f"condition {key} is not in the manifest's grid",
                row["object_id"],
            )
        if row["fill_fraction"] != c.weight_levels.get(row["weight_level"], row["fill_fraction"]):
            report.add(
                "conditions", file, f"{row['trial_id']}: fill_fraction != its weight level's"
            )
        grip = c.grip_force_n.get(str(row["force_level"]))
        if grip is None or abs(grip - row["grip_force_n"]) > 1e-9:
            report.add("conditions", file, f"{row['trial_id']}: grip_force_n != its force level's")
        first = masses.setdefault((row["object_id"], row["weight_level"]), row["mass_kg"])
        if first != row["mass_kg"]:
            report.add(
                "conditions", file, f"{row['trial_id']}: mass_kg differs within its weight level"
            )
    for key, number in seen.items():
        if number > 1:
            report.add("conditions", file, f"condition {key} appears {number} times", key[0])
    missing = len(grid) - len(set(seen) & grid)
    if missing != manifest.counts.unstable_dropped:
        message = f"{missing} conditions have no trial, manifest counts.unstable_dropped says "
        report.add("conditions", file, message + str(manifest.counts.unstable_dropped))
    for object_id in manifest.objects:
        by_level = {level: m for (oid, level), m in masses.items() if oid == object_id}
        ordered = [by_level[level] for level in c.weight_levels if level in by_level]
        fills = [c.weight_levels[level] for level in c.weight_levels if level in by_level]
        pairs = sorted(zip(fills, ordered, strict=True))
        if any(b[1] < a[1] for a, b in itertools.pairwise(pairs)):
            report.add("conditions", file, "mass does not grow with the fill", object_id)


def _check_counts(
    rows: list[dict[str, Any]], manifest: TactileManifest, report: CheckReport
) -> None:
    counts, file = manifest.counts, layout.MANIFEST
    objects = list(dict.fromkeys(r["object_id"] for r in rows))
    actual = {
        "trials": len(rows),
        "objects": len(objects),
        "success": sum(r["success"] for r in rows),
        "failure": sum(not r["success"] for r in rows),
    }
    for key, value in actual.items():
        if getattr(counts, key) != value:
            report.add(
                "counts", file, f"counts.{key} = {getattr(counts, key)}, trials.parquet has {value}"
            )
    for split in layout.SPLITS:
        number = sum(r["split"] == split for r in rows)
        if getattr(counts.trials_per_split, split) != number:
            report.add("counts", file, f"counts.trials_per_split.{split} != {number} in the table")
    if objects != manifest.objects:
        report.add("counts", file, "objects != the object order of trials.parquet")
    if [r["row"] for r in rows] != list(range(len(rows))):
        report.add("counts", layout.TRIALS_TABLE, "column row is not 0, 1, ... in table order")


def _check_split(
    rows: list[dict[str, Any]], manifest: TactileManifest, report: CheckReport
) -> None:
    test = Fraction(str(manifest.split.test_fraction))
    fractions = (1 - test, Fraction(0), test)
    for object_id in manifest.objects:
        chosen = [r for r in rows if r["object_id"] == object_id]
        for success in (True, False):  # stratified: each label is split by the rule
            labelled = [r for r in chosen if r["success"] is success]
            train, _, n_test = split_counts(len(labelled), fractions)
            found = (
                sum(r["split"] == "train" for r in labelled),
                sum(r["split"] == "test" for r in labelled),
            )
            if found != (train, n_test):
                kind = "successes" if success else "failures"
                message = (
                    f"{kind}: train/test = {found[0]}/{found[1]}, the rule gives {train}/{n_test}"
                )
                report.add("split", layout.TRIALS_TABLE, message, object_id)
        _check_split_rule(chosen, manifest, fractions, report)


def _check_split_rule(
    chosen: list[dict[str, Any]],
    manifest: TactileManifest,
    fractions: tuple[Fraction, Fraction, Fraction],
    report: CheckReport,
) -> None:
    """One object's trials are in the splits ``assign_splits`` gives them, keyed by
    condition index as the publisher does (weight levels in the order the object's trials
    hold them, which is the config's: the manifest stores its levels with sorted keys)."""
    if not chosen:
        return
    object_id, c = chosen[0]["object_id"], manifest.conditions
    levels = dict.fromkeys(r["weight_level"] for r in chosen)
    levels.update(dict.fromkeys(c.weight_levels))
    conditions = object_conditions(
        object_id,
        {level: c.weight_levels.get(level, 0.0) for level in levels},
        c.force_levels_ma,
        c.directions,
        c.trials_per_condition,
    )
    index = {condition.trial_id: condition.condition_index for condition in conditions}
    unknown = [r["trial_id"] for r in chosen if r["trial_id"] not in index]
    if unknown:
        message = f"trial_id {unknown[0]} is not one of its conditions' ids ({len(unknown)} such)"
        report.add("split", layout.TRIALS_TABLE, message, object_id)
        return
    codes = assign_splits(
        np.array([index[r["trial_id"]] for r in chosen]),
        np.array([r["success"] for r in chosen], dtype=bool),
        fractions,
        manifest.split.seed,
        object_id,
        stratified=True,
    )
    for row, code in zip(chosen, codes, strict=True):
        wanted = layout.SPLITS[0] if code == 0 else layout.SPLITS[-1]
        if row["split"] != wanted:
            message = (
                f"{row['trial_id']}: in split {row['split']}, the split rule (seed "
                f"{manifest.split.seed}, assign_splits) puts it in {wanted}"
            )
            report.add("split", layout.TRIALS_TABLE, message, object_id)


def _expected_shapes(
    manifest: TactileManifest, n_trials: int, n_time: int
) -> dict[str, tuple[int, ...]]:
    s = manifest.sensors
    width, height = s.image_size_px
    views, phases = len(s.views), len(s.phases)
    return {
        "tactile": (n_trials, n_time, len(s.taxels.names)),
        "joints": (n_trials, n_time, len(s.joint_names)),
        "actuator_force": (n_trials, n_time, len(s.actuator_names)),
        "slip_m": (n_trials, n_time),
        "object_rise_m": (n_trials, n_time),
        "images": (n_trials, views, phases, height, width, 3),
        "depth": (n_trials, views, phases, height, width),
    }


def _check_arrays(
    root: Path, rows: list[dict[str, Any]], manifest: TactileManifest, report: CheckReport
) -> dict[str, Any] | None:
    """Arrays by name when their layout is right (else None, with problems)."""
    import zarr

    file = layout.TRIALS_ZARR
    group = zarr.open_group(root / file, mode="r")
    if layout.TIME_ARRAY not in group:
        report.add("arrays", file, f"array {layout.TIME_ARRAY!r} missing")
        return None
    time_s = np.asarray(group[layout.TIME_ARRAY][:])
    period = 1.0 / manifest.sensors.sample_rate_hz
    if time_s.ndim != 1 or not np.allclose(np.diff(time_s), period):
        report.add("arrays", file, f"time_s is not a {period:g} s grid")
    shapes = _expected_shapes(manifest, len(rows), len(time_s))
    arrays: dict[str, Any] = {layout.TIME_ARRAY: time_s}
    for name, shape in shapes.items():
        if name not in group:
            report.add("arrays", file, f"array {name!r} missing")
            continue
        array = group[name]
        dtype = layout.ZARR_ARRAYS[name][0]
        if tuple(array.shape) != shape:
            report.add("arrays", file, f"{name} has shape {array.shape}, expected {shape}")
            continue
        if str(array.dtype) != dtype:
            report.add("arrays", file, f"{name} has dtype {array.dtype}, expected {dtype}")
        if tuple(array.chunks) != (1, *shape[1:]):
            report.add("arrays", file, f"{name} chunks {array.chunks} != one chunk per trial")
        arrays[name] = array
    if group.attrs.get("trial_ids") != [r["trial_id"] for r in rows]:
        report.add("arrays", file, "attribute trial_ids != the trial_id column of trials.parquet")
    if group.attrs.get("taxel_names") != manifest.sensors.taxels.names:
        report.add("arrays", file, "attribute taxel_names != manifest sensors.taxels.names")
    return arrays if len(arrays) == len(shapes) + 1 else None


def _phase_bounds_s(manifest: TactileManifest) -> tuple[float, float, float]:
    """(lift start, lift end, end of the record) in seconds."""
    bounds = manifest.phase_bounds_s()
    return bounds["lift"][0], bounds["lift"][1], bounds["hold"][1]


def _check_trial(
    row: dict[str, Any],
    arrays: dict[str, Any],
    protocol: dict[str, Any],
    bounds: tuple[float, float, float],
    report: CheckReport,
) -> None:
    """One trial's values and labels against its sequences."""
    file, where = layout.TRIALS_ZARR, row["trial_id"]
    index, time_s = row["row"], arrays[layout.TIME_ARRAY]
    for name in ("tactile", "joints", "actuator_force", "slip_m", "object_rise_m"):
        values = np.asarray(arrays[name][index])
        if not np.isfinite(values).all():
            report.add("finite-values", file, f"{name} of {where} has NaN or Inf", row["object_id"])
    if (np.asarray(arrays["tactile"][index]) < 0.0).any():
        report.add(
            "finite-values", file, f"tactile of {where} has negative forces", row["object_id"]
        )
    slip = np.asarray(arrays["slip_m"][index], dtype=np.float64)
    lift_start, lift_end, end = bounds
    after = time_s >= lift_start - _TIME_TOLERANCE_S
    crossed = np.flatnonzero(after & (slip > protocol["drop_threshold_m"]))
    drop_s = float(time_s[crossed[0]]) if crossed.size else None
    if (drop_s is None) != (row["drop_s"] is None) or (
        drop_s is not None and abs(drop_s - row["drop_s"]) > _TIME_TOLERANCE_S
    ):
        report.add("labels", file, f"{where}: drop_s {row['drop_s']} but slip_m says {drop_s}")
    if row["success"] != (drop_s is None):
        report.add("labels", file, f"{where}: success {row['success']} but slip_m says otherwise")
    onset = row["slip_onset_s"]
    if onset is not None:
        first = np.flatnonzero(after & (slip > protocol["slip_threshold_m"]))
        if not lift_start - _TIME_TOLERANCE_S <= onset <= end + _TIME_TOLERANCE_S:
            report.add("labels", file, f"{where}: slip_onset_s {onset} outside the lift and hold")
        elif first.size and onset > time_s[first[0]] + _TIME_TOLERANCE_S:
            report.add(
                "labels", file, f"{where}: slip_onset_s {onset} after slip_m crossed the threshold"
            )
    if row["drop_s"] is not None and (onset is None or onset >= row["drop_s"]):
        report.add(
            "labels", layout.TRIALS_TABLE, f"{where}: the slip onset does not precede the drop"
        )
    first_slip = np.flatnonzero(after & (slip > protocol["slip_threshold_m"]))
    if onset is None and first_slip.size:  # the onset may come earlier (a turn), never be lost
        report.add("labels", file, f"{where}: no slip_onset_s, but slip_m crossed the threshold")
    rise = np.asarray(arrays["object_rise_m"][index], dtype=np.float64)
    _check_summaries(row, slip[after], rise, file, report)
    reason, wanted = row["failure_reason"], None
    if drop_s is not None and reason != "sim_unstable":  # the trial's rule, from its arrays
        if np.nanmax(rise[after]) < protocol["lifted_min_m"]:
            wanted = "not_lifted"
        else:
            in_lift = drop_s <= lift_end + _TIME_TOLERANCE_S  # the trial's rule is by sample
            wanted = "dropped_during_lift" if in_lift else "dropped_during_hold"
    if wanted is not None and reason != wanted:
        message = f"{where}: failure_reason {reason} but slip_m and object_rise_m say {wanted}"
        report.add("labels", layout.TRIALS_TABLE, message)


def _check_summaries(
    row: dict[str, Any], slip: np.ndarray, rise: np.ndarray, file: str, report: CheckReport
) -> None:
    """The table's per-trial figures are those of the stored sequences (float32 values)."""
    for column, value in (("max_slip_m", np.nanmax(slip)), ("final_rise_m", rise[-1])):
        if row.get(column) is not None and abs(row[column] - float(value)) > 1e-6:
            report.add(
                "labels",
                file,
                f"{row['trial_id']}: {column} {row[column]:.6g} but the sequence gives "
                f"{float(value):.6g}",
            )


def _release_hand(root: Path, manifest: TactileManifest) -> HandSpec | None:
    """The hand the release ships (its folder ``layout.hand``), or None when it does not load
    (the assets check names why)."""
    try:
        return load_hand_spec(root / manifest.layout.hand)
    except (ValueError, KeyError, OSError):
        return None


def _trial_rows(rows: list[dict[str, Any]], n_trials: int) -> list[dict[str, Any] | None]:
    """The table row of each array index (``row``), None where none has it."""
    by_index: list[dict[str, Any] | None] = [None] * n_trials
    for row in rows:
        if 0 <= row["row"] < n_trials:
            by_index[row["row"]] = row
    return by_index


def _report_trials(
    report: CheckReport,
    check: str,
    bad: np.ndarray,
    trials: list[dict[str, Any] | None],
    message: str,
) -> None:
    """One problem for the trials ``bad`` (indices), naming the first and how many."""
    first = trials[int(bad[0])]
    where = f"trial {first['trial_id']}" if first is not None else f"array index {int(bad[0])}"
    more = f" and {len(bad) - 1} more trials" if len(bad) > 1 else ""
    object_id = None if first is None else first["object_id"]
    report.add(check, layout.TRIALS_ZARR, f"{message} in {where}{more}", object_id)


def _check_joint_ranges(
    rows: list[dict[str, Any]],
    arrays: dict[str, Any],
    hand: HandSpec,
    manifest: TactileManifest,
    report: CheckReport,
) -> None:
    """Every recorded joint angle inside the shipped hand's range, within the trajectories'
    tolerance for MuJoCo's soft limits, and J3 = J2 where the hand couples them."""
    names = list(hand.joint_names)
    if names != manifest.sensors.joint_names:
        message = f"sensors.joint_names != the shipped hand's joints {names[:3]}…"
        report.add("joint-limits", layout.MANIFEST, message)
        return
    joints = np.asarray(arrays["joints"][:], dtype=np.float64)  # trial x time x joint
    trials = _trial_rows(rows, joints.shape[0])
    lower, upper = np.asarray(hand.joint_lower_rad), np.asarray(hand.joint_upper_rad)
    # NaN compares False: finite-values names it
    outside = (joints < lower - TRAJECTORY_JOINT_LIMIT_TOLERANCE_RAD) | (
        joints > upper + TRAJECTORY_JOINT_LIMIT_TOLERANCE_RAD
    )
    for joint in np.flatnonzero(outside.any(axis=(0, 1))):
        bad = np.flatnonzero(outside[:, :, joint].any(axis=1))
        values = joints[bad[0], outside[bad[0], :, joint], joint]
        message = (
            f"joints: {names[joint]} at {values[0]:.4g} rad, outside "
            f"[{lower[joint]:.4g}, {upper[joint]:.4g}] "
            f"(tolerance {TRAJECTORY_JOINT_LIMIT_TOLERANCE_RAD})"
        )
        _report_trials(report, "joint-limits", bad, trials, message)
    index = {name: i for i, name in enumerate(names)}
    for coupling in hand.couplings:
        follower, leader = (
            joints[..., index[coupling.follower]],
            joints[..., index[coupling.leader]],
        )
        wrong = np.abs(follower - coupling.ratio * leader) > COUPLING_TOLERANCE_RAD
        bad = np.flatnonzero(wrong.any(axis=1))
        if bad.size:
            message = (
                f"joints: {coupling.follower} != {coupling.ratio:g} × {coupling.leader} "
                f"(tolerance {COUPLING_TOLERANCE_RAD} rad)"
            )
            _report_trials(report, "joint-limits", bad, trials, message)


# Stored as float32 means of clamped float64 forces: a relative rounding of ~6e-8.
_FORCE_RELATIVE_TOLERANCE = 1e-6


def _check_actuator_forces(
    root: Path,
    rows: list[dict[str, Any]],
    arrays: dict[str, Any],
    hand: HandSpec,
    manifest: TactileManifest,
    report: CheckReport,
) -> None:
    """The trial clamps every drive to ``force_fraction(force level)`` of the hand's force
    limit (MuJoCo ``forcerange``), so no recorded force may exceed it."""
    names = list(hand.actuator_names)
    if names != manifest.sensors.actuator_names:
        message = f"sensors.actuator_names != the shipped hand's actuators {names[:3]}…"
        report.add("actuator-forces", layout.MANIFEST, message)
        return
    payload = json.loads((root / manifest.protocol.file).read_text())
    protocol = protocol_from_overrides(payload["protocol"])
    forces = np.abs(np.asarray(arrays["actuator_force"][:], dtype=np.float64))
    trials = _trial_rows(rows, forces.shape[0])
    fractions = np.array(
        [np.inf if row is None else protocol.force_fraction(row["force_level"]) for row in trials]
    )
    limits = fractions[:, None] * np.asarray(hand.actuator_force_limits_nm)[None, :]
    over = forces > limits[:, None, :] * (1 + _FORCE_RELATIVE_TOLERANCE)
    for actuator in np.flatnonzero(over.any(axis=(0, 1))):
        bad = np.flatnonzero(over[:, :, actuator].any(axis=1))
        first = trials[int(bad[0])]
        peak = float(forces[bad[0], :, actuator].max())
        message = (
            f"actuator_force: {names[actuator]} reaches {peak:.4g} N·m, beyond its limit "
            f"{limits[bad[0], actuator]:.4g} N·m at {first['force_level'] if first else '?'} "
            f"mA (the hand's {hand.actuator_force_limits_nm[actuator]:.4g} N·m at "
            f"{protocol.rated_current_ma:g} mA)"
        )
        _report_trials(report, "actuator-forces", bad, trials, message)


def _check_assets(root: Path, manifest: TactileManifest, report: CheckReport) -> None:
    import mujoco

    for object_id in manifest.objects:
        folder = f"{layout.MESHES_DIR}/{object_id}"
        for name in (layout.MESH_FILE, layout.MJCF_FILE):
            if not (root / folder / name).is_file():
                report.add("assets", f"{folder}/{name}", "missing", object_id)
        if (root / folder / layout.MJCF_FILE).is_file():
            check_object_model(root / folder / layout.MJCF_FILE, folder, object_id, report)
        if (root / folder / layout.MESH_FILE).is_file():
            check_object_mesh(root / folder / layout.MESH_FILE, folder, object_id, report)
    for key in ("mjcf", "tactile_mjcf"):
        file = getattr(manifest.hand, key)
        problem = path_problem(root, file)
        if problem or not (root / file).is_file():
            report.add("assets", file, problem or f"hand {key} missing")
            continue
        try:
            model = mujoco.MjModel.from_xml_path(str(root / file))
        except ValueError as error:
            report.add("assets", file, f"MuJoCo cannot load it: {str(error).splitlines()[0]}")
            continue
        if key == "mjcf":
            check_hand_folder(
                root, layout.HAND_DIR, manifest.hand.name, manifest.hand.model_sha256, report
            )
        if key == "tactile_mjcf":
            sites = {model.site(i).name for i in range(model.nsite)}
            absent = [n for n in manifest.sensors.taxels.names if n not in sites]
            if absent or model.nsensor < len(manifest.sensors.taxels.names):
                report.add("assets", file, f"lacks taxel sites or sensors (e.g. {absent[:1]})")
    _check_params_file(root, manifest, report)


def _check_params_file(root: Path, manifest: TactileManifest, report: CheckReport) -> None:
    """``tactile_params.json``: its schema, its own hashes, then the manifest's hashes."""
    file = manifest.protocol.file
    problem = path_problem(root, file)
    if problem:
        report.add("assets", file, problem)
        return
    try:
        payload = json.loads((root / file).read_text())
    except (OSError, ValueError) as error:
        report.add("assets", file, f"unreadable: {error}")
        return
    problems = tactile_params_problems(payload)
    for problem in problems:
        report.add("assets", file, problem)
    if not problems and (
        payload["protocol_sha256"] != manifest.protocol.protocol_sha256
        or payload["params_sha256"] != manifest.protocol.params_sha256
    ):
        report.add("assets", file, "hashes != manifest protocol hashes")
    if not problems:
        _check_params_config(payload, manifest, file, report)


def _check_params_config(
    payload: dict[str, Any], manifest: TactileManifest, file: str, report: CheckReport
) -> None:
    """The protocol and physics the file holds are those the recorded ``tactile`` section
    gives (its ``protocol`` and ``params`` overrides on the defaults, as the stage resolved
    them). A config without that section, or one this version cannot parse, is skipped."""
    from graspdata.config import TactileStageConfig

    section = manifest.pipeline_config.get("tactile")
    if not isinstance(section, dict):
        return
    try:
        config = TactileStageConfig.model_validate(section)
    except ValueError:
        return
    for key, expected, overrides, added in (
        ("protocol", config.tactile_protocol(), config.protocol, frozenset()),
        ("params", config.sim_params(), config.params, ADDED_FIELDS),
    ):
        for problem in settings_differences(expected, payload[key], overrides, added):
            message = f"{key}.{problem}: not what pipeline_config.tactile.{key} gives"
            report.add("assets", file, message)


def _card_statements(m: TactileManifest) -> list[Stated]:
    """What a visual-tactile card (``graspdata.tactile.card``) states of its manifest. The
    weight levels are left out: the manifest stores them with sorted keys, the card in the
    config's order."""
    counts, c, sensors = m.counts, m.conditions, m.sensors
    test = m.split.test_fraction
    identity = {"name": m.name, "version": m.version, "pipeline_config": m.pipeline_config}
    return [
        *card_figures.identity_statements(identity, counts.trials, "tactile"),
        Stated(
            "summary",
            r"^(\d+) visual-tactile grasp trials of the (\S+) hand on (\d+) objects "
            r"\((\d+) successful, (\d+) failed\)",
            (counts.trials, m.hand.name, counts.objects, counts.success, counts.failure),
        ),
        Stated(
            "trials per split table",
            r"^\| (train|val|test|all) \| (\d+) \| \d+ \|$",
            [
                *((s, getattr(counts.trials_per_split, s)) for s in layout.SPLITS),
                ("all", counts.trials),
            ],
            table="| split | trials | successes |",
            every=True,
        ),
        Stated(
            "successes of all trials",
            r"^\| all \| \d+ \| (\d+) \|$",
            (counts.success,),
            table="| split | trials | successes |",
        ),
        Stated(
            "instances",
            r"^- \*\*Instances\.\*\* (\d+) simulated grasp trials of the (\S+) hand on (\d+) "
            r"objects: weight levels .+?, force levels (.+?) mA, directions (.+?), (\d+) trials "
            r"each\.$",
            (
                counts.trials,
                m.hand.name,
                counts.objects,
                ", ".join(str(f) for f in c.force_levels_ma),
                ", ".join(c.directions),
                c.trials_per_condition,
            ),
        ),
        Stated(
            "split rule",
            r"^- \*\*Splits\.\*\* train/test (\S+):(\S+) per object, stratified by success, "
            r"seed (\d+)\.$",
            (f"{1 - test:g}", f"{test:g}", m.split.seed),
        ),
        Stated(
            "unstable trials left out",
            r"^- Numerically unstable trials are left out \((\d+)\)\.$",
            (counts.unstable_dropped,),
        ),
        Stated(
            "unstable trials left out (statistics)",
            r"Numerically unstable trials left out: (\d+)\.$",
            (counts.unstable_dropped,),
        ),
        Stated(
            "provenance",
            r"Generated by graspdata (\S+) \(pipeline `([^`]+)`, config sha256 `([0-9a-f]+)…`",
            (
                m.software.graspdata,
                (m.pipeline_config.get("pipeline") or {}).get("name"),
                m.pipeline_config_sha256[:16],
            ),
        ),
        Stated(
            "simulation",
            r"^- MuJoCo (\S+); protocol and physics in `[^`]+` \(protocol sha256 `([0-9a-f]+)…`",
            (m.software.mujoco, m.protocol.protocol_sha256[:16]),
        ),
        Stated(
            "sensors",
            r"^- Sensors at (\S+) Hz: (\d+) taxels",
            (f"{sensors.sample_rate_hz:g}", len(sensors.taxels.names)),
        ),
        Stated(
            "version and format",
            r"version (\S+) is immutable\. Release layout format (\S+) \(([^)]+)\)\.$",
            (m.version, m.format_version, layout.KIND),
        ),
    ]


def _check_content(root: Path, data: dict[str, Any], report: CheckReport) -> None:
    """Every content check of a visual-tactile release."""
    manifest = parse_tactile_manifest(data)[0]
    if manifest is None:
        for name, _ in CONTENT_CHECKS:
            report.skip(name, "manifest.json breaks its schema")
        return
    rows: list[dict[str, Any]] | None = None
    with report.guard("table-schema", layout.TRIALS_TABLE):
        table = pq.read_table(root / layout.TRIALS_TABLE)
        problems = table_problems(table, layout.TRIALS_SCHEMA)
        for problem in problems:
            report.add("table-schema", layout.TRIALS_TABLE, problem)
        rows = None if problems else table.to_pylist()
    if rows is None:
        for check in (
            "conditions",
            "counts",
            "split",
            "arrays",
            "finite-values",
            "labels",
            "joint-limits",
            "actuator-forces",
        ):
            report.skip(check, "trials.parquet is missing or breaks its schema")
    else:
        for check, function in (
            ("conditions", _check_conditions),
            ("counts", _check_counts),
            ("split", _check_split),
        ):
            with report.guard(check, layout.TRIALS_TABLE):
                function(rows, manifest, report)
        arrays = None
        with report.guard("arrays", layout.TRIALS_ZARR):
            arrays = _check_arrays(root, rows, manifest, report)
        if arrays is None:
            for check in ("finite-values", "labels", "joint-limits", "actuator-forces"):
                report.skip(check, "trials.zarr is missing or malformed")
        else:
            with report.guard("labels", layout.TRIALS_ZARR):
                protocol = json.loads((root / manifest.protocol.file).read_text())["protocol"]
                bounds = _phase_bounds_s(manifest)
                for row in rows:
                    _check_trial(row, arrays, protocol, bounds, report)
            hand = _release_hand(root, manifest)
            if hand is None:
                for check in ("joint-limits", "actuator-forces"):
                    report.skip(check, "the hand folder does not load (see assets)")
            else:
                with report.guard("joint-limits", layout.TRIALS_ZARR):
                    _check_joint_ranges(rows, arrays, hand, manifest, report)
                with report.guard("actuator-forces", layout.TRIALS_ZARR):
                    _check_actuator_forces(root, rows, arrays, hand, manifest, report)
    with report.guard("assets", layout.MESHES_DIR):
        _check_assets(root, manifest, report)
    with report.guard("data-card", layout.DATA_CARD):
        check_data_card(root, report)
    with report.guard(card_figures.CHECK[0], layout.DATA_CARD):
        card_figures.check_card_figures(root, layout.DATA_CARD, _card_statements(manifest), report)
    return report


def tactile_release_files(root: Path, manifest: dict[str, Any]) -> ReleaseFiles:
    """What ``graspdata.tactile.publish`` writes: the trial table, ``trials.zarr`` (the
    layout's arrays and the time axis), the object folders, the hand folder with the
    sensorised MJCF, the protocol file, the card and its plots."""
    from graspdata.tactile.card import PLOT_FILES

    hand = manifest.get("hand")
    mjcfs = [hand.get(key) for key in ("mjcf", "tactile_mjcf")] if isinstance(hand, dict) else []
    arrays = {name: 1 + len(axes) for name, (_, axes, _) in layout.ZARR_ARRAYS.items()}
    rules = (
        exact(layout.TRIALS_TABLE),
        *zarr_rules(layout.TRIALS_ZARR, {**arrays, layout.TIME_ARRAY: 1}),
        *object_folder_rules(layout.MESHES_DIR),
        exact(layout.PARAMS_FILE),
        exact(layout.DATA_CARD),
        *(exact(path) for path in PLOT_FILES.values()),
    )
    loaded = hand_folder_loads(root, layout.HAND_DIR, mjcfs)
    return ReleaseFiles(layout.KIND, rules, layout.HAND_DIR, loaded)


RELEASE_KIND = ReleaseKind(
    name=layout.KIND,
    format_version=layout.FORMAT_VERSION,
    schema=layout.MANIFEST_SCHEMA,
    content_checks=CONTENT_CHECKS,
    manifest_problems=lambda manifest: parse_tactile_manifest(manifest)[1],
    check_content=_check_content,
    checksums_since="1.1.0",
    release_files=tactile_release_files,
)
