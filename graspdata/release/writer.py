"""The grasp release kind's build step: a plan's grasps, objects, clouds, meshes and hand.

Publishing (staging, the full check, the atomic rename, the identical-republish rule,
the data card copy) is the shared path of every kind, :mod:`graspdata.release.publish`.

Determinism: part files, tables and the Zarr store are pure functions of the data,
JSON is written with sorted keys, PNGs without a software stamp, nothing carries a
timestamp; the same plan therefore gives byte-identical files.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.atomic import sha256_json
from graspdata.release import layout
from graspdata.release.assets import copy_hand_files, copy_object_files
from graspdata.release.clouds import write_clouds
from graspdata.release.datacard import CardFacts, render_data_card, write_plots
from graspdata.release.grasp_files import GraspPartWriter
from graspdata.release.integrity import PARQUET_WRITE
from graspdata.release.manifest import software_versions
from graspdata.release.plan import ReleasePlan
from graspdata.release.publish import (
    BuiltRelease,
    ReleaseError,
    ReleaseExistsError,
    publish_release,
)
from graspdata.release.split import split_table
from graspdata.release.stats import GraspStats
from graspdata.release.trials import TRIAL_PARAMS_NAME, read_trials
from graspdata.schemas import arrow_schema
from graspdata.workdir import objects_dir, trial_path, trials_dir

LABEL_AUDIT_NAME = "audit.json"  # written by graspdata.sim.stage.run_label_audit

log = logging.getLogger(__name__)


@dataclass
class ReleaseSummary:
    """Where a release was published and what it holds."""

    path: Path
    content_sha256: str
    counts: dict[str, Any]
    data_card_copy: Path | None
    seconds: dict[str, float] = field(default_factory=dict)
    already_published: bool = False  # the version existed with exactly these bytes

    def published_paths(self) -> list[Path]:
        """The release folder (what the end of ``graspdata run`` prints)."""
        return [self.path]


@dataclass
class _ObjectOutput:
    split_counts: tuple[int, int, int]
    grasps_file: str
    row_groups: dict[str, int | None]  # split -> row group of grasps_file (None: empty)


def _check_hand(table: pa.Table, plan: ReleasePlan, path: Path) -> None:
    for column, expected in (("hand_name", plan.hand.name), ("hand_version", plan.hand.version)):
        values = pc.unique(table.column(column)).to_pylist()
        if values and values != [expected]:
            raise ReleaseError(f"{path}: {column} {values} != {expected!r} of the release")


def _write_grasps(
    root: Path, plan: ReleasePlan, stats: GraspStats
) -> tuple[list[str], dict[str, _ObjectOutput]]:
    schema = arrow_schema(layout.GRASPS_SCHEMA)
    writer = GraspPartWriter(root, schema, plan.max_rows_per_file)
    outputs: dict[str, _ObjectOutput] = {}
    try:
        for object_id in plan.experience_order:
            path = trial_path(plan.workdir, object_id)
            trials = read_trials(path, object_id, plan.params_sha256)
            _check_hand(trials, plan, path)
            grasps = split_table(trials, object_id, plan.split)
            split = grasps.column("split")
            train, val, test = (int(pc.sum(pc.equal(split, s)).as_py() or 0) for s in layout.SPLITS)
            relpath, groups = writer.write_object(grasps)
            stats.add_object(trials, grasps, (train, val, test))
            outputs[object_id] = _ObjectOutput((train, val, test), relpath, groups)
    finally:
        writer.close()
    return writer.parts, outputs


def _object_rows(plan: ReleasePlan, outputs: dict[str, _ObjectOutput]) -> list[dict[str, Any]]:
    """Release object rows: kept objects in experience order, then dropped in table order."""
    by_id = {r["object_id"]: r for r in plan.object_rows}
    kept = []
    for index, object_id in enumerate(plan.experience_order):
        row, out = by_id[object_id], outputs[object_id]
        kept.append(
            {
                **row,
                "experience_index": index,
                "n_train": out.split_counts[0],
                "n_val": out.split_counts[1],
                "n_test": out.split_counts[2],
                "grasps_file": out.grasps_file,
                **{layout.ROW_GROUP_COLUMNS[s]: out.row_groups[s] for s in layout.SPLITS},
            }
        )
    return kept + [dict(r) for r in plan.object_rows if not r["kept"]]


def _copy_object_assets(root: Path, plan: ReleasePlan) -> list[tuple[np.ndarray, np.ndarray]]:
    """Copy meshes, hulls and MJCF of every kept object; return their clouds."""
    clouds = []
    for object_id in plan.experience_order:
        source = objects_dir(plan.workdir) / object_id
        copy_object_files(source, root / layout.MESHES_DIR / object_id)
        try:
            with np.load(source / "cloud.npz") as cloud:
                clouds.append((cloud["points"], cloud["normals"]))
        except (OSError, KeyError) as error:
            raise ReleaseError(f"{source / 'cloud.npz'}: cannot read cloud ({error})") from None
    return clouds


def _label_audit(plan: ReleasePlan) -> dict[str, Any]:
    """The label audits of the trials, when the config asked for them (``audit.json``).

    The half-timestep figures, and under ``hold`` the hold test's counts (the dropped
    grasp ids stay in the workdir's ``audit.json``). With a ``[simulate]`` section the
    audit is published only when it audited these trials with its ``audit_trials`` and
    seed (one left by another run, or a config without an audit, publishes none);
    without one (a release-only config) the workdir's audit is taken as it is.
    """
    from graspdata.sim.stage import audit_key, current_audit

    simulate = plan.config.simulate
    if simulate is not None:
        if not simulate.audit_trials:
            return {}
        n_trials, seed = simulate.audit_trials, plan.config.pipeline.seed
        key = audit_key(plan.workdir, plan.params_sha256, plan.hand.name, n_trials, seed)
        audit = current_audit(plan.workdir, key)
        if audit is None:
            return {}
    else:
        path = trials_dir(plan.workdir) / LABEL_AUDIT_NAME
        if not path.is_file():
            return {}
        audit = json.loads(path.read_text())
    keys = ("n_trials", "n_success_agree", "n_label_agree", "agreement_fraction")
    keys += ("success_agreement_fraction", "nominal_timestep_s", "audit_timestep_s", "seed")
    summary = {k: audit[k] for k in keys if k in audit}
    hold = audit.get("hold")
    if hold and hold.get("n_grasps"):
        hold_keys = ("duration_s", "n_grasps", "n_held_palm_down", "n_held_palm_up")
        hold_keys += ("held_fraction_palm_down", "held_fraction_palm_up")
        summary["hold"] = {k: hold[k] for k in hold_keys}
    return {"label_audit": summary}


def _manifest_core(
    plan: ReleasePlan,
    rows: list[dict[str, Any]],
    stats: GraspStats,
    parts: list[str],
    mjcf: str,
    points_per_cloud: int,
) -> dict[str, Any]:
    config = plan.config.resolved_for("release")
    hand = plan.hand
    reasons = plan.filter_result.reason_counts
    return {
        "kind": layout.KIND,
        "format_version": layout.FORMAT_VERSION,
        "name": plan.name,
        "version": plan.version,
        "software": software_versions(),
        "pipeline_config": config,
        "pipeline_config_sha256": sha256_json(config),
        "simulation": {
            "mujoco_versions": sorted(stats.mujoco_versions),
            "params_sha256": plan.params_sha256,
            "trial_params": layout.TRIAL_PARAMS,
            **_label_audit(plan),
        },
        "hand": {
            "name": hand.name,
            "version": hand.version,
            "model_sha256": hand.model_sha256,
            "joint_names": list(hand.joint_names),
            "joint_lower_rad": list(hand.joint_lower_rad),
            "joint_upper_rad": list(hand.joint_upper_rad),
            "couplings": [
                {"follower": c.follower, "leader": c.leader, "ratio": c.ratio}
                for c in hand.couplings
            ],
            "finger_names": list(hand.finger_names),
            "mjcf": mjcf,
            "root_body": hand.root_body,
        },
        "filter": plan.filter_result.config.model_dump(mode="json"),
        "split": {
            "ratios": plan.split.ratios.model_dump(mode="json"),
            "seed": plan.split.seed,
            "rounding": "largest-remainder",
            "stratified_by_success": plan.split.stratified,
            "include_failures": plan.split.include_failures,
        },
        "order": plan.order_rule,
        "counts": {
            "objects_total": len(rows),
            "objects_kept": len(plan.experience_order),
            "objects_dropped": len(rows) - len(plan.experience_order),
            "drop_reasons": reasons,
            "grasps_total": stats.released_total,
            "grasps": {s: stats.per_split[s] for s in layout.SPLITS},
            "grasps_success": stats.released_success,
            "grasps_failure": stats.released_failure,
            "points_per_cloud": points_per_cloud,
        },
        "experience_order": list(plan.experience_order),
        "layout": {
            "objects": layout.OBJECTS_TABLE,
            "grasps": parts,
            "clouds": layout.CLOUDS,
            "meshes": layout.MESHES_DIR,
            "hand": layout.HAND_DIR,
            "data_card": layout.DATA_CARD,
        },
    }


def _build(root: Path, plan: ReleasePlan) -> BuiltRelease:
    """Write every file of the release but the card and manifest under ``root``."""
    stats = GraspStats()
    parts, outputs = _write_grasps(root, plan, stats)
    rows = _object_rows(plan, outputs)
    table = pa.Table.from_pylist(rows, schema=arrow_schema(layout.OBJECTS_SCHEMA))
    pq.write_table(table, root / layout.OBJECTS_TABLE, **PARQUET_WRITE)
    clouds = _copy_object_assets(root, plan)
    points_per_cloud = write_clouds(
        root / layout.CLOUDS, plan.experience_order, range(len(clouds)), clouds
    )
    mjcf = f"{layout.HAND_DIR}/{copy_hand_files(plan.hand, root / layout.HAND_DIR)}"
    shutil.copyfile(trials_dir(plan.workdir) / TRIAL_PARAMS_NAME, root / layout.TRIAL_PARAMS)
    core = _manifest_core(plan, rows, stats, parts, mjcf, points_per_cloud)
    facts = CardFacts(core, rows, stats, plan.license, plan.trial_params)
    write_plots(root, facts)
    return BuiltRelease(core, lambda prefix: render_data_card(facts, plot_prefix=prefix))


def write_release(
    plan: ReleasePlan, releases_dir: Path, data_cards_dir: Path | None, verify: bool = True
) -> ReleaseSummary:
    """Build the release of ``plan`` and publish it as ``RELEASES/<name>/<version>``.

    When the version is already published, the release is built anyway and compared
    byte for byte: identical content is an idempotent success (``already_published``;
    a rerun of a finished ``graspdata run`` must succeed), different content is a
    ``ReleaseExistsError``, since a published version never changes.
    """
    published = publish_release(
        layout.release_dir(releases_dir, plan.name, plan.version),
        lambda root: _build(root, plan),
        data_cards_dir,
        verify,
        new_version_hint=(
            "publish under a new version: [release] version in the config, or "
            "graspdata release --force NEW_VERSION"
        ),
    )
    return ReleaseSummary(
        published.path,
        published.content_sha256,
        published.manifest["counts"],
        published.data_card_copy,
        already_published=published.already_published,
    )


__all__ = ["ReleaseError", "ReleaseExistsError", "ReleaseSummary", "write_release"]
