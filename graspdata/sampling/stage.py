"""The sampling stage: grasp candidates for every usable object, one Parquet file each.

Per object the output ``WORKDIR/candidates/<object_id>.parquet`` carries a cache
key in its schema metadata (the object's processed content, the sampling config,
the seed, the hand model and the sampler version); a rerun whose key matches
skips the object, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import atomic_path, sha256_json
from graspdata.config import PipelineConfig, SampleStageConfig
from graspdata.executors import Executor
from graspdata.hand_folders import HAND_PATH_VARIABLE, HandFolderError
from graspdata.hands import HandSpec, get_hand, get_hand_of_run, require_hand
from graspdata.hands.collision import PregraspCollisionChecker
from graspdata.objects.mjcf import load_object_spec
from graspdata.objects.processing import CLOUD_NAME
from graspdata.objects.table import read_records, require_object_table
from graspdata.sampling.sampler import CollisionTest, GraspCandidate, sample_candidates
from graspdata.schemas import arrow_schema
from graspdata.stage import (
    Stage,
    StageContext,
    StageLine,
    StageStatus,
    StatusContext,
    combine_counts,
    parquet_rows,
)
from graspdata.tasks import run_tasks
from graspdata.workdir import (
    CACHE_KEY_METADATA,
    HAND_METADATA,
    candidates_dir,
    objects_dir,
    read_cache_key,
)

log = logging.getLogger(__name__)

# Bump when sampling changes its output for the same inputs: invalidates caches.
SAMPLER_VERSION = 1
SCHEMA_NAME = "candidates"


@dataclass(frozen=True)
class SampleJob:
    """Everything a worker needs to sample one object (picklable)."""

    object_id: str
    object_dir: Path
    object_cache_key: str
    config: SampleStageConfig
    seed: int
    out_dir: Path
    hand_sha256: str | None = None  # the driver's model: a worker with another is refused
    roles_sha256: str | None = None  # ... and its grasp_roles.json, which the model hash lacks


@dataclass(frozen=True)
class SampleOutcome:
    """What sampling one object produced."""

    object_id: str
    n_candidates: int
    n_collision_free: int
    cache_hit: bool
    seconds: float


@dataclass
class SampleStageSummary:
    """What a run of the sampling stage did."""

    outcomes: list[SampleOutcome] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def n_candidates(self) -> int:
        return sum(o.n_candidates for o in self.outcomes)


def sample_cache_key(job: SampleJob, hand: HandSpec) -> str:
    """Hash of everything that determines an object's candidates: the object, the
    sampler, its config and seed, the hand model and how its joints take the preshapes."""
    return sha256_json(
        {
            "sampler_version": SAMPLER_VERSION,
            "object_cache_key": job.object_cache_key,
            "config": job.config.model_dump(mode="json"),
            "seed": job.seed,
            "hand_sha256": hand.model_sha256,
            "grasp_roles_sha256": hand.require_grasp_roles().sha256,
        }
    )


def candidates_to_table(
    candidates: list[GraspCandidate], cache_key: str, hand_name: str
) -> pa.Table:
    """Candidates as an Arrow table with the published schema, the cache key and the hand."""
    columns: dict[str, list[Any]] = {name: [] for name in arrow_schema(SCHEMA_NAME).names}
    for candidate in candidates:
        for name in columns:
            value = getattr(candidate, name)
            columns[name].append(value.tolist() if isinstance(value, np.ndarray) else value)
    schema = arrow_schema(SCHEMA_NAME).with_metadata(
        {CACHE_KEY_METADATA: cache_key.encode(), HAND_METADATA: hand_name.encode()}
    )
    return pa.Table.from_pydict(columns, schema=schema)


def sample_object(job: SampleJob) -> SampleOutcome:
    """Sample one object's candidates unless an up-to-date file exists."""
    start = time.perf_counter()
    hand = get_hand_of_run(job.config.hand, job.hand_sha256)
    roles = hand.require_grasp_roles().sha256
    if job.roles_sha256 is not None and roles != job.roles_sha256:
        raise HandFolderError(
            f"hand {hand.name!r} in this worker ({hand.folder}) has grasp_roles.json sha256 "
            f"{roles[:12]}…, the run's has {job.roles_sha256[:12]}…: list the same hand folder "
            f"in {HAND_PATH_VARIABLE} on every node"
        )
    key = sample_cache_key(job, hand)
    target = job.out_dir / f"{job.object_id}.parquet"
    if target.is_file() and read_cache_key(target) == key:
        table = pq.read_table(target, columns=["pregrasp_collision_free"])
        free = int(np.sum(table.column(0).to_numpy()))
        return SampleOutcome(job.object_id, table.num_rows, free, True, 0.0)
    with np.load(job.object_dir / CLOUD_NAME) as cloud:
        points, normals = cloud["points"], cloud["normals"]
    collides = pregrasp_collision_test(hand, job.object_dir)
    candidates = sample_candidates(
        job.object_id, points, normals, hand, job.config, job.seed, collides=collides
    )
    with atomic_path(target) as tmp:
        pq.write_table(candidates_to_table(candidates, key, hand.name), tmp, compression="zstd")
    free = sum(c.pregrasp_collision_free for c in candidates)
    return SampleOutcome(job.object_id, len(candidates), free, False, time.perf_counter() - start)


def pregrasp_collision_test(hand: HandSpec, object_dir: Path) -> CollisionTest:
    """A test that says whether a candidate's pre-grasp penetrates the object's hulls."""
    checker = PregraspCollisionChecker(hand, load_object_spec(object_dir))

    def collides(candidate: GraspCandidate) -> bool:
        return checker.collides(
            candidate.pregrasp_wrist_translation,
            candidate.pregrasp_wrist_quaternion_wxyz,
            candidate.pregrasp_joint_angles,
        )

    return collides


def build_candidates(
    workdir: Path,
    config: SampleStageConfig,
    seed: int = 0,
    executor: Executor | None = None,
    show_progress: bool = False,
) -> SampleStageSummary:
    """Sample candidates for every object of the workdir that was not rejected."""
    start = time.perf_counter()
    out_dir = candidates_dir(workdir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = [r for r in read_records(workdir) if r["status"] != "rejected"]
    driver_hand = get_hand(config.hand)
    hand_sha256 = driver_hand.model_sha256
    roles_sha256 = driver_hand.require_grasp_roles().sha256
    jobs = [
        SampleJob(
            r["object_id"],
            objects_dir(workdir) / r["object_id"],
            r["cache_key"],
            config,
            seed,
            out_dir,
            hand_sha256,
            roles_sha256,
        )
        for r in records
    ]
    summary = SampleStageSummary()
    results = run_tasks(sample_object, jobs, executor, "sample", show_progress)
    summary.failures = {jobs[i].object_id: error for i, error in sorted(results.errors.items())}
    summary.outcomes = results.in_order()
    summary.seconds = time.perf_counter() - start
    return summary


def _run(ctx: StageContext) -> SampleStageSummary:
    assert ctx.config.sample is not None
    require_object_table(ctx.workdir, "sample")
    result = build_candidates(
        ctx.workdir,
        ctx.config.sample,
        ctx.config.pipeline.seed,
        ctx.executor,
        show_progress=ctx.show_progress,
    )
    free = sum(o.n_collision_free for o in result.outcomes)
    log.info(
        "sample: %d candidates on %d objects (%d collision-free pre-grasps, %d cached objects)",
        result.n_candidates,
        len(result.outcomes),
        free,
        sum(o.cache_hit for o in result.outcomes),
    )
    for object_id, error in result.failures.items():
        log.warning("sample failed for %s: %s", object_id, error)
    return result


def _line(sample: SampleStageSummary, seconds: float) -> StageLine:
    return StageLine(
        "sample",
        seconds,
        f"{sample.n_candidates} candidates",
        sum(o.cache_hit for o in sample.outcomes),
        len(sample.failures),
        f"{len(sample.outcomes)} objects",
        facts={"failures": dict(sample.failures)},
    )


def _status(ctx: StatusContext) -> StageStatus:
    config, workdir = ctx.config, ctx.workdir
    assert config.sample is not None
    hand = get_hand(config.sample.hand)
    failed_ids = ctx.run.failed.get("sample", {})
    done = pending = stale = failed = rows = 0
    for record in read_records(workdir):
        if record["status"] == "rejected":
            continue
        object_id = record["object_id"]
        job = SampleJob(
            object_id,
            objects_dir(workdir) / object_id,
            record["cache_key"],
            config.sample,
            config.pipeline.seed,
            candidates_dir(workdir),
        )
        path = candidates_dir(workdir) / f"{object_id}.parquet"
        if path.is_file() and read_cache_key(path) == sample_cache_key(job, hand):
            done += 1
            rows += parquet_rows(path)
        elif object_id in failed_ids:
            failed += 1
        elif path.is_file():
            stale += 1
        else:
            pending += 1
    expected = (done + pending + stale + failed) * config.sample.candidates_per_object
    detail = f"candidates {rows}/{expected}"
    state = combine_counts(done, pending, stale, failed)
    return StageStatus("sample", state, done, pending, stale, failed, detail)


def _preflight(config: PipelineConfig) -> None:
    """The configured hand loads and can be sampled (it has its grasp roles)."""
    require_hand(config.sample.hand, "sample", sampling=True)


STAGE = Stage("sample", _run, _line, _status, preflight=_preflight)
