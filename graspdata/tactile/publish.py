"""Publish the visual-tactile trials as a release ``RELEASES/<name>/<version>/``.

This module is the kind's build step; publishing is the path every release kind shares
(:mod:`graspdata.release.publish`: staging folder, full check, atomic rename, the
identical-republish rule, the data card copy), and ``manifest.json`` lists the sha256
and size of every file and carries no timestamp, so the same inputs give the same bytes.

Contents (``graspdata.tactile.layout``):

- ``trials.parquet``: one row per trial (``schemas/tactile-trials.schema.json``), objects
  in configured order, each object's trials in condition order;
- ``trials.zarr``: Zarr v3 arrays whose first axis is the trial (row ``row`` of the
  table), one chunk per trial: ``tactile``, ``joints``, ``actuator_force``, ``slip_m``,
  ``object_rise_m``, ``images``, ``depth``, and ``time_s`` (the shared time axis);
- ``meshes/<object_id>/``, ``hand/`` (with the sensorised MJCF), ``tactile_params.json``;
- ``data_card.md`` and ``plots/``.

The split is seed 002's 80:20, per object and stratified by success (largest-remainder
counts, ``graspdata.release.split``), so every object and both labels are in both
splits and adding an object never moves another object's trials.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import zarr

from graspdata.atomic import sha256_json, write_json_atomic
from graspdata.hands import HandSpec
from graspdata.release.assets import copy_hand_files, copy_object_files
from graspdata.release.integrity import PARQUET_WRITE, zarr_chunk_codecs
from graspdata.release.layout import release_dir
from graspdata.release.manifest import software_versions
from graspdata.release.publish import BuiltRelease, ReleaseError, publish_release
from graspdata.release.split import assign_splits
from graspdata.schemas import arrow_schema
from graspdata.tactile import layout
from graspdata.tactile.card import render_card, write_plots
from graspdata.tactile.conditions import FillModel
from graspdata.tactile.manifest_model import TactileManifest
from graspdata.tactile.protocol import TactileProtocol
from graspdata.tactile.stage import ARRAY_NAMES, TactileJob, read_shard_arrays, read_shard_table
from graspdata.tactile.taxels import add_taxels, taxel_layout
from graspdata.trial_params import SimParams
from graspdata.workdir import objects_dir

log = logging.getLogger(__name__)
_SPLIT_CODES = {0: "train", 2: "test"}  # assign_splits' codes: 0 train, 1 val, 2 test


@dataclass(frozen=True)
class TactileReleaseSettings:
    """What a visual-tactile release is, besides its trials."""

    name: str
    version: str
    license: str
    seed: int
    test_fraction: float
    hand: HandSpec
    protocol: TactileProtocol
    params: SimParams
    fill_model: FillModel
    weight_levels: dict[str, float]
    force_levels_ma: list[int]
    directions: list[str]
    trials_per_condition: int
    pipeline_config: dict[str, Any]

    @property
    def split_fractions(self) -> tuple[Fraction, Fraction, Fraction]:
        """(train, val, test) for ``assign_splits``; this release has no validation split."""
        test = Fraction(str(self.test_fraction))
        return 1 - test, Fraction(0), test


@dataclass
class TactileReleaseSummary:
    """Where the release went and what it holds."""

    path: Path
    content_sha256: str
    counts: dict[str, Any]
    data_card_copy: Path | None
    already_published: bool = False
    unstable_dropped: int = 0


def _split_rows(
    tables: list[pa.Table], jobs: list[TactileJob], settings: TactileReleaseSettings
) -> pa.Table:
    """All shard rows in job order with ``split`` and ``row`` added (per-object split)."""
    table = pa.concat_tables(tables)
    index = {c.trial_id: c.condition_index for job in jobs for c in job.conditions}
    ids = table.column("trial_id").to_pylist()
    objects = np.asarray(table.column("object_id").to_pylist())
    success = np.asarray(table.column("success").to_pylist(), dtype=bool)
    condition_index = np.array([index[t] for t in ids])
    splits = np.empty(len(ids), dtype=object)
    for object_id in dict.fromkeys(objects.tolist()):
        rows = np.flatnonzero(objects == object_id)
        codes = assign_splits(
            condition_index[rows],
            success[rows],
            settings.split_fractions,
            settings.seed,
            object_id,
            stratified=True,
        )
        splits[rows] = [_SPLIT_CODES[int(c)] for c in codes]
    table = table.append_column("split", pa.array(splits.tolist(), pa.string()))
    table = table.append_column("row", pa.array(np.arange(len(ids), dtype=np.int32)))
    return table.cast(arrow_schema(layout.TRIALS_SCHEMA))


def _write_zarr(
    path: Path,
    jobs: list[TactileJob],
    n_trials: int,
    trial_ids: list[str],
    layout_names: dict[str, Any],
) -> None:
    """Every shard's arrays at their rows, one chunk per trial."""
    root = zarr.open_group(path, mode="w-", zarr_format=3)
    root.attrs.update(
        {
            "description": "visual-tactile grasp trials; the first axis is trials.parquet row",
            "trial_ids": trial_ids,
            "trials_table": layout.TRIALS_TABLE,
            **layout_names,
        }
    )
    arrays: dict[str, Any] = {}
    start = 0
    for job in jobs:
        shard = read_shard_arrays(job)
        if not arrays:
            for name in ARRAY_NAMES:
                dtype, axes, unit = layout.ZARR_ARRAYS[name]
                item = shard[name].shape[1:]
                arrays[name] = root.create_array(
                    name,
                    shape=(n_trials, *item),
                    chunks=(1, *item),
                    dtype=dtype,
                    compressors=zarr_chunk_codecs(),
                    attributes={"axes": ["trial", *axes], "unit": unit},
                )
            time_s = root.create_array(
                layout.TIME_ARRAY,
                shape=shard[layout.TIME_ARRAY].shape,
                dtype="float64",
                compressors=zarr_chunk_codecs(),
            )
            time_s[:] = shard[layout.TIME_ARRAY]
            time_s.attrs.update({"unit": "s", "axes": ["time"]})
        stop = start + len(shard[ARRAY_NAMES[0]])
        for name in ARRAY_NAMES:
            arrays[name][start:stop] = shard[name].astype(layout.ZARR_ARRAYS[name][0])
        start = stop
    if start != n_trials:
        raise ReleaseError(f"{path}: {start} trials of arrays for {n_trials} table rows")


def _sensor_facts(settings: TactileReleaseSettings) -> dict[str, Any]:
    hand, protocol = settings.hand, settings.protocol
    return {
        "sample_rate_hz": protocol.sample_rate_hz,
        "tactile_unit": "N (sum of contact normal forces per taxel, window mean)",
        "taxels": taxel_layout(hand).to_json(),
        "joint_names": list(hand.joint_names),
        "actuator_names": list(hand.actuator_names),
        "views": list(layout.VIEWS),
        "phases": list(layout.PHASES),
        "image_size_px": list(protocol.image_size_px),
        "depth_unit": "mm, 0 = no return",
    }


def _manifest_core(
    settings: TactileReleaseSettings, table: pa.Table, mjcf: str, tactile_mjcf: str, unstable: int
) -> dict[str, Any]:
    rows = table.select(["object_id", "split", "success"]).to_pylist()
    objects = list(dict.fromkeys(r["object_id"] for r in rows))
    hand = settings.hand
    config = settings.pipeline_config
    return {
        "kind": layout.KIND,
        "format_version": layout.FORMAT_VERSION,
        "name": settings.name,
        "version": settings.version,
        "software": software_versions(),
        "pipeline_config": config,
        "pipeline_config_sha256": sha256_json(config),
        "hand": {
            "name": hand.name,
            "version": hand.version,
            "model_sha256": hand.model_sha256,
            "mjcf": f"{layout.HAND_DIR}/{mjcf}",
            "tactile_mjcf": f"{layout.HAND_DIR}/{tactile_mjcf}",
            "root_body": hand.root_body,
        },
        "protocol": {
            "file": layout.PARAMS_FILE,
            "protocol_sha256": settings.protocol.params_hash(),
            "params_sha256": settings.params.params_hash(),
            "phases": settings.protocol.phase_bounds_s(),
        },
        "sensors": _sensor_facts(settings),
        "conditions": {
            "weight_levels": settings.weight_levels,
            "force_levels_ma": list(settings.force_levels_ma),
            "grip_force_n": {
                str(f): settings.protocol.grip_force_n(f) for f in settings.force_levels_ma
            },
            "directions": list(settings.directions),
            "trials_per_condition": settings.trials_per_condition,
            "fill": {
                "density_kg_m3": settings.fill_model.fill_density_kg_m3,
                "volume_fraction": settings.fill_model.fill_volume_fraction,
                "empty_mass_kg": settings.fill_model.empty_mass_kg,
            },
        },
        "split": {
            "test_fraction": settings.test_fraction,
            "seed": settings.seed,
            "per_object": True,
            "stratified_by_success": True,
            "rounding": "largest-remainder",
        },
        "counts": {
            "objects": len(objects),
            "trials": len(rows),
            "trials_per_split": {s: sum(r["split"] == s for r in rows) for s in layout.SPLITS},
            "success": sum(r["success"] for r in rows),
            "failure": sum(not r["success"] for r in rows),
            "unstable_dropped": unstable,
        },
        "objects": objects,
        "layout": {
            "trials": layout.TRIALS_TABLE,
            "arrays": layout.TRIALS_ZARR,
            "meshes": layout.MESHES_DIR,
            "hand": layout.HAND_DIR,
            "params": layout.PARAMS_FILE,
            "data_card": layout.DATA_CARD,
        },
    }


def _build(
    root: Path,
    workdir: Path,
    jobs: list[TactileJob],
    settings: TactileReleaseSettings,
    unstable: int,
) -> BuiltRelease:
    tables = [read_shard_table(job) for job in jobs]
    table = _split_rows(tables, jobs, settings)
    pq.write_table(table, root / layout.TRIALS_TABLE, **PARQUET_WRITE)
    taxels = taxel_layout(settings.hand)
    names = {
        "taxel_names": list(taxels.names),
        "joint_names": list(settings.hand.joint_names),
        "actuator_names": list(settings.hand.actuator_names),
        "views": list(layout.VIEWS),
        "phases": list(layout.PHASES),
    }
    _write_zarr(
        root / layout.TRIALS_ZARR, jobs, table.num_rows, table.column("trial_id").to_pylist(), names
    )
    for object_id in dict.fromkeys(table.column("object_id").to_pylist()):
        copy_object_files(objects_dir(workdir) / object_id, root / layout.MESHES_DIR / object_id)
    hand_dir = root / layout.HAND_DIR
    mjcf = copy_hand_files(settings.hand, hand_dir)
    spec = settings.hand.load_mjspec()
    add_taxels(spec, settings.hand)
    # beside the hand's MJCF, whose relative mesh and texture paths it keeps
    tactile_mjcf = (Path(mjcf).parent / f"{settings.hand.name}_tactile.xml").as_posix()
    (hand_dir / tactile_mjcf).write_text(spec.to_xml())
    write_json_atomic(
        root / layout.PARAMS_FILE,
        {
            "protocol": json.loads(settings.protocol.to_json()),
            "protocol_sha256": settings.protocol.params_hash(),
            "params": json.loads(settings.params.to_json()),
            "params_sha256": settings.params.params_hash(),
        },
    )
    core = _manifest_core(settings, table, mjcf, tactile_mjcf, unstable)
    write_plots(root, table)
    typed = TactileManifest.model_validate(json.loads(json.dumps({**core, "files": {}})))
    return BuiltRelease(
        core, lambda prefix: render_card(typed, table, settings.license, plot_prefix=prefix)
    )


def publish_tactile_release(
    workdir: Path,
    jobs: Sequence[TactileJob],
    settings: TactileReleaseSettings,
    releases_dir: Path,
    data_cards_dir: Path | None,
    unstable_dropped: int = 0,
    verify: bool = True,
) -> TactileReleaseSummary:
    """Build the release from the jobs' shards and publish it (checked unless ``verify`` off)."""
    published = publish_release(
        release_dir(releases_dir, settings.name, settings.version),
        lambda root: _build(root, Path(workdir), list(jobs), settings, unstable_dropped),
        data_cards_dir,
        verify,
        new_version_hint="publish under a new tactile.version",
    )
    return TactileReleaseSummary(
        published.path,
        published.content_sha256,
        published.manifest["counts"],
        published.data_card_copy,
        published.already_published,
        unstable_dropped,
    )
