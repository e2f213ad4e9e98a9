"""The visual-tactile stage: every condition of every chosen object through the trial.

Work is split per (object, weight level): each job compiles one scene (the fill is part
of the model), opens its cameras once and runs that level's force × direction × trial
conditions. A job writes ``WORKDIR/tactile/shards/<object_id>__<level>.parquet`` (one
row per trial, the release's trial columns without ``split`` and ``row``) and a
``.npz`` beside it with the sequences and images in the same row order. The parquet
file carries a cache key of everything that decides its content, so a rerun with the
same inputs skips the job and an interrupted run resumes.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import atomic_path, sha256_json
from graspdata.executors import Executor
from graspdata.hands import get_hand_of_run
from graspdata.objects.mjcf import load_object_spec
from graspdata.objects.table import read_records
from graspdata.schemas import arrow_schema
from graspdata.tactile.cameras import Cameras
from graspdata.tactile.conditions import FillModel, TrialCondition, object_conditions, trial_seed
from graspdata.tactile.layout import TIME_ARRAY, TRIALS_SCHEMA, ZARR_ARRAYS
from graspdata.tactile.protocol import TactileProtocol
from graspdata.tactile.scene import build_tactile_scene
from graspdata.tactile.trial import FailureReason, TrialRecord, TrialRunner, TrialSpec
from graspdata.tasks import run_tasks
from graspdata.trial_params import SimParams
from graspdata.workdir import CACHE_KEY_METADATA, objects_dir, read_cache_key, tactile_dir

log = logging.getLogger(__name__)

# Bump when the stage's output changes for the same inputs: invalidates caches.
TACTILE_STAGE_VERSION = 1
RELEASE_ONLY_COLUMNS = ("split", "row")
ARRAY_NAMES = tuple(ZARR_ARRAYS)


def shard_schema() -> pa.Schema:
    """The trial columns a shard holds: the release schema less ``split`` and ``row``."""
    schema = arrow_schema(TRIALS_SCHEMA)
    for name in RELEASE_ONLY_COLUMNS:
        schema = schema.remove(schema.get_field_index(name))
    return schema


@dataclass(frozen=True)
class TactileJob:
    """One object at one weight level: everything a worker needs (picklable)."""

    object_id: str
    object_dir: Path
    object_cache_key: str | None
    volume_m3: float
    weight_level: str
    conditions: tuple[TrialCondition, ...]
    seed: int
    hand_name: str
    protocol: TactileProtocol
    params: SimParams
    fill_model: FillModel
    out_dir: Path
    # the driver's hand model: a worker with another is refused. Not in the cache key,
    # which hashes the worker's model (the same one, once accepted) and never the job
    hand_sha256: str | None = None

    @property
    def name(self) -> str:
        return f"{self.object_id}__{self.weight_level}"

    @property
    def table_path(self) -> Path:
        return self.out_dir / f"{self.name}.parquet"

    @property
    def arrays_path(self) -> Path:
        return self.out_dir / f"{self.name}.npz"


@dataclass(frozen=True)
class TactileOutcome:
    """What one job produced (counts only; the data is in its shard files)."""

    name: str
    n_trials: int
    n_success: int
    n_unstable: int
    cache_hit: bool
    seconds: float
    sim_steps: int


@dataclass
class TactileStageSummary:
    """What a run of the visual-tactile stage did."""

    outcomes: list[TactileOutcome] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def n_trials(self) -> int:
        return sum(o.n_trials for o in self.outcomes)

    @property
    def n_success(self) -> int:
        return sum(o.n_success for o in self.outcomes)

    @property
    def simulated_seconds(self) -> float:
        """Wall time of the jobs that ran (cache hits excluded)."""
        return sum(o.seconds for o in self.outcomes if not o.cache_hit)

    @property
    def simulated_trials(self) -> int:
        return sum(o.n_trials for o in self.outcomes if not o.cache_hit)


def job_cache_key(job: TactileJob, hand_sha256: str) -> str:
    """Hash of everything that decides a shard's content."""
    return sha256_json(
        {
            "stage_version": TACTILE_STAGE_VERSION,
            "object": job.object_cache_key,
            "volume_m3": job.volume_m3,
            "weight_level": job.weight_level,
            "conditions": [c.trial_id for c in job.conditions],
            "fill_fractions": sorted({c.fill_fraction for c in job.conditions}),
            "seed": job.seed,
            "protocol_sha256": job.protocol.params_hash(),
            "params_sha256": job.params.params_hash(),
            "fill_model": [
                job.fill_model.fill_density_kg_m3,
                job.fill_model.fill_volume_fraction,
                job.fill_model.empty_mass_kg,
            ],
            "hand_sha256": hand_sha256,
            "mujoco": mujoco.__version__,
        }
    )


def trial_row(
    condition: TrialCondition,
    seed: int,
    record: TrialRecord,
    mass_kg: float,
    com_shift_m: float,
    protocol: TactileProtocol,
) -> dict[str, Any]:
    """One shard row (the release's trial columns without ``split`` and ``row``)."""
    return {
        "trial_id": condition.trial_id,
        "object_id": condition.object_id,
        "weight_level": condition.weight_level,
        "fill_fraction": condition.fill_fraction,
        "mass_kg": mass_kg,
        "com_shift_m": com_shift_m,
        "force_level": int(round(condition.force_level_ma)),
        "grip_force_n": protocol.grip_force_n(condition.force_level_ma),
        "direction": condition.direction,
        "trial_index": condition.trial_index,
        "seed": seed,
        "position_error_m": np.asarray(record.position_error_m, dtype=np.float32).tolist(),
        "grasp_height_m": record.grasp_height_m,
        "success": record.success,
        "failure_reason": None if record.failure_reason is None else str(record.failure_reason),
        "slip_onset_s": record.slip_onset_s,
        "drop_s": record.drop_s,
        "max_slip_m": record.max_slip_m,
        "final_rise_m": record.final_rise_m,
        "taxels_at_lift": record.taxels_at_lift,
    }


def run_job(job: TactileJob) -> TactileOutcome:
    """Simulate one object at one weight level unless an up-to-date shard exists.

    Numerically unstable trials (MuJoCo warnings) are left out of the shard and counted;
    their arrays are incomplete and must not be released.
    """
    start = time.perf_counter()
    hand = get_hand_of_run(job.hand_name, job.hand_sha256)  # its own GRASPDATA_HAND_PATH
    key = job_cache_key(job, hand.model_sha256)
    if job.arrays_path.is_file() and read_cache_key(job.table_path) == key:
        table = pq.read_table(job.table_path, columns=["success"])
        n_success = int(np.sum(table.column("success").to_numpy(zero_copy_only=False)))
        unstable = len(job.conditions) - table.num_rows
        return TactileOutcome(job.name, table.num_rows, n_success, unstable, True, 0.0, 0)
    fill_fraction = job.conditions[0].fill_fraction
    fill = job.fill_model.fill(job.volume_m3, fill_fraction)
    scene = build_tactile_scene(
        hand,
        load_object_spec(job.object_dir),
        fill,
        job.params,
        job.protocol.image_size_px,
        empty_mass_kg=job.fill_model.empty_mass_kg,
    )
    rows, records, unstable, steps = [], [], 0, 0
    with Cameras(scene) as cameras:
        runner = TrialRunner(scene, job.protocol, cameras)
        for condition in job.conditions:
            seed = trial_seed(job.seed, condition.trial_id)
            record = runner.run(TrialSpec(condition.direction, condition.force_level_ma, seed))
            steps += record.steps
            if record.failure_reason is FailureReason.SIM_UNSTABLE:
                unstable += 1
                continue
            com_shift = scene.filled.com_shift_m(scene.empty)
            rows.append(
                trial_row(condition, seed, record, scene.filled.mass_kg, com_shift, job.protocol)
            )
            records.append(record)
    _write_shard(job, key, rows, records)
    return TactileOutcome(
        job.name,
        len(rows),
        sum(r["success"] for r in rows),
        unstable,
        False,
        time.perf_counter() - start,
        steps,
    )


def _write_shard(
    job: TactileJob, key: str, rows: list[dict[str, Any]], records: list[TrialRecord]
) -> None:
    """The arrays first, then the table whose cache key vouches for both."""
    if not records:
        raise RuntimeError(f"{job.name}: every trial was numerically unstable")
    arrays = {name: np.stack([getattr(r, name) for r in records]) for name in ARRAY_NAMES}
    arrays[TIME_ARRAY] = records[0].time_s
    with atomic_path(job.arrays_path) as tmp:
        with open(tmp, "wb") as handle:
            np.savez_compressed(handle, **arrays)
    schema = shard_schema().with_metadata({CACHE_KEY_METADATA: key.encode()})
    with atomic_path(job.table_path) as tmp:
        pq.write_table(pa.Table.from_pylist(rows, schema=schema), tmp, compression="zstd")


def read_shard_table(job: TactileJob) -> pa.Table:
    """A job's trial rows (without the cache-key metadata)."""
    return pq.read_table(job.table_path).replace_schema_metadata(None)


def read_shard_arrays(job: TactileJob) -> dict[str, np.ndarray]:
    """A job's sequences and images, in the row order of its table."""
    rows = pq.read_metadata(job.table_path).num_rows
    with np.load(job.arrays_path) as arrays:
        loaded = {name: arrays[name] for name in (*ARRAY_NAMES, TIME_ARRAY)}
    if any(len(loaded[name]) != rows for name in ARRAY_NAMES):
        raise ValueError(f"{job.arrays_path}: arrays do not match the {rows} rows of its table")
    return loaded


def select_objects(
    workdir: Path,
    object_ids: list[str] | None,
    families: list[str] | None,
    max_objects: int | None,
) -> list[dict[str, Any]]:
    """Object table rows to run: the listed ids (in that order), else the accepted objects
    of the listed families (table order), at most ``max_objects``."""
    records = [r for r in read_records(workdir) if r["status"] != "rejected"]
    if not records:
        raise ValueError(f"{workdir}: no accepted objects; run the objects stage first")
    by_id = {r["object_id"]: r for r in records}
    if object_ids is not None:
        missing = [oid for oid in object_ids if oid not in by_id]
        if missing:
            raise ValueError(f"tactile.object_ids: {missing[0]!r} is not an accepted object")
        chosen = [by_id[oid] for oid in object_ids]
    else:
        chosen = [r for r in records if families is None or r["family"] in families]
    if max_objects is not None and len(chosen) < max_objects:
        log.warning(
            "tactile: max_objects is %d, but only %d accepted objects match",
            max_objects,
            len(chosen),
        )
    chosen = chosen[:max_objects] if max_objects is not None else chosen
    if not chosen:
        raise ValueError("tactile: no object matches object_ids/families")
    return chosen


def plan_jobs(
    workdir: Path,
    objects: list[dict[str, Any]],
    weight_levels: dict[str, float],
    force_levels_ma: list[int],
    directions: list[str],
    trials_per_condition: int,
    seed: int,
    hand_name: str,
    protocol: TactileProtocol,
    params: SimParams,
    fill_model: FillModel,
    hand_sha256: str | None = None,
) -> list[TactileJob]:
    """One job per (object, weight level), objects in the given order; ``hand_sha256``:
    the driver's model of ``hand_name``, which a worker's must be."""
    out_dir = tactile_dir(workdir) / "shards"
    jobs = []
    for record in objects:
        conditions = object_conditions(
            record["object_id"], weight_levels, force_levels_ma, directions, trials_per_condition
        )
        for level in weight_levels:
            jobs.append(
                TactileJob(
                    object_id=record["object_id"],
                    object_dir=objects_dir(workdir) / record["object_id"],
                    object_cache_key=record["cache_key"],
                    volume_m3=float(record["volume_m3"]),
                    weight_level=level,
                    conditions=tuple(c for c in conditions if c.weight_level == level),
                    seed=seed,
                    hand_name=hand_name,
                    protocol=protocol,
                    params=params,
                    fill_model=fill_model,
                    out_dir=out_dir,
                    hand_sha256=hand_sha256,
                )
            )
    return jobs


def run_jobs(
    jobs: list[TactileJob], executor: Executor | None = None, show_progress: bool = False
) -> TactileStageSummary:
    """Run every job (in parallel where the executor allows); failures are collected."""
    start = time.perf_counter()
    summary = TactileStageSummary()
    results = run_tasks(run_job, jobs, executor, "tactile", show_progress)
    summary.failures = {jobs[i].name: error for i, error in sorted(results.errors.items())}
    summary.outcomes = results.in_order()
    summary.seconds = time.perf_counter() - start
    return summary
