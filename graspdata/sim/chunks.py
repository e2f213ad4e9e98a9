"""Simulation work in chunks of candidates: the unit an executor schedules.

Why chunks: an object is 200 (quickstart) to 20 000 (full size) trials whose cost varies
fourfold between objects (a mug's sixteen hulls against a box's one), so object-sized
tasks leave one worker idle while another finishes the last expensive object, and a run
that dies loses hours of an object's trials. A chunk is a fixed range ``[start, stop)``
of one object's candidate indices. Its rows go to
``trials/chunks/<object_id>/<start>-<stop>.parquet``, keyed by the object's cache key and
the range; once every chunk of an object exists they are concatenated in candidate order
into ``trials/<object_id>.parquet`` and the chunk folder is removed.

The merged file has the same bytes whatever the chunk size: a trial depends only on its
candidate row (``run_trial`` resets the reused ``MjData``; ``graspdata replay`` relies on
the same fact), and the merged table is rebuilt contiguous before it is written.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import atomic_path, sha256_json
from graspdata.executors import Executor, TaskResult, describe_exception
from graspdata.hands import get_hand_of_run
from graspdata.schemas import arrow_schema
from graspdata.sim.object_trials import SCHEMA_NAME, ObjectTrials, SimulateJob, trial_row
from graspdata.tasks import run_tasks
from graspdata.workdir import CACHE_KEY_METADATA, read_cache_key

if TYPE_CHECKING:
    from graspdata.hands import HandSpec

# Candidates per task, by default an eighth of the object's (so two workers share even a
# single object), at least 10 and at most 100: up to 1.4-5 s of physics per task at the
# measured 14-51 CPU-ms per trial, so a task's fixed cost (a read, a write, the IPC; the
# scene is reused per process, see _object_trials) stays near 1 %, while the full-size
# config's 20 000 candidates per object make 200 tasks each. The ranges depend only on the
# object's candidate count, never on the workers, so a resumed run finds its chunks.
MIN_CHUNK_SIZE = 10
MAX_CHUNK_SIZE = 100
CHUNKS_PER_OBJECT = 8
CHUNKS_DIR = "chunks"


def default_chunk_size(n_candidates: int) -> int:
    """The chunk size used for an object of ``n_candidates`` when none is given."""
    wanted = -(-n_candidates // CHUNKS_PER_OBJECT)
    return min(MAX_CHUNK_SIZE, max(MIN_CHUNK_SIZE, wanted))


def chunk_ranges(n_candidates: int, chunk_size: int) -> list[tuple[int, int]]:
    """Consecutive ``(start, stop)`` ranges of at most ``chunk_size`` covering ``n``."""
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be at least 1, got {chunk_size}")
    return [(s, min(s + chunk_size, n_candidates)) for s in range(0, n_candidates, chunk_size)]


def chunks_dir(out_dir: Path, object_id: str) -> Path:
    """``trials/chunks/<object_id>``: one object's finished chunks before the merge."""
    return Path(out_dir) / CHUNKS_DIR / object_id


def chunk_path(out_dir: Path, object_id: str, start: int, stop: int) -> Path:
    """The file of one chunk."""
    return chunks_dir(out_dir, object_id) / f"{start:06d}-{stop:06d}.parquet"


def chunk_key(object_key: str, start: int, stop: int) -> str:
    """A chunk's cache key: the object's key (all trial inputs) and the range."""
    return sha256_json({"object_key": object_key, "start": start, "stop": stop})


@dataclass(frozen=True)
class SimulateChunk:
    """One task: candidates ``[start, stop)`` of ``job``'s object (picklable)."""

    job: SimulateJob
    object_key: str
    start: int
    stop: int

    @property
    def object_id(self) -> str:
        return self.job.object_id

    @property
    def path(self) -> Path:
        return chunk_path(self.job.out_dir, self.job.object_id, self.start, self.stop)


@dataclass(frozen=True)
class ChunkOutcome:
    """What one chunk produced (or found already written)."""

    object_id: str
    start: int
    stop: int
    n_trials: int
    n_success: int
    sim_steps: int
    cache_hit: bool
    seconds: float
    cpu_seconds: float = 0.0  # this process's CPU time: the cost model's contention-free unit


def _counts(path: Path) -> tuple[int, int, int]:
    table = pq.read_table(path, columns=["success", "sim_steps"])
    success = table.column("success").to_numpy()
    return table.num_rows, int(np.sum(success)), int(np.sum(table.column("sim_steps").to_numpy()))


_cached_trials: tuple[tuple[str, str], ObjectTrials] | None = None


def _object_trials(chunk: SimulateChunk, hand: HandSpec) -> ObjectTrials:
    """The object's scene and penetration target, reused by consecutive chunks of the same
    object in this worker process: the trial resets its ``MjData``, so reuse changes no
    result, and small chunks then cost no repeated setup (~0.1 s per object)."""
    global _cached_trials
    key = (str(chunk.job.object_dir), chunk.object_key)
    if _cached_trials is None or _cached_trials[0] != key:
        _cached_trials = (key, ObjectTrials(hand, chunk.job.object_dir, chunk.job.params))
    return _cached_trials[1]


def simulate_chunk(chunk: SimulateChunk) -> ChunkOutcome:
    """Run one chunk's trials unless its file exists with the same key (a resumed run)."""
    begin, begin_cpu = time.perf_counter(), time.process_time()
    key = chunk_key(chunk.object_key, chunk.start, chunk.stop)
    target = chunk.path
    if target.is_file() and read_cache_key(target) == key:
        n, n_success, steps = _counts(target)
        return ChunkOutcome(chunk.object_id, chunk.start, chunk.stop, n, n_success, steps, True, 0)
    job = chunk.job
    hand = get_hand_of_run(job.hand_name, job.hand_sha256)
    table = pq.read_table(job.candidates_path).slice(chunk.start, chunk.stop - chunk.start)
    trials = _object_trials(chunk, hand)
    params_sha256 = job.params.params_hash()
    candidates = table.to_pylist()
    # Every trial first, then every penetration: interleaved, the penetration's mesh work
    # evicted the scene from the CPU caches and slowed the next trial's steps ~20 %.
    results = [trials.run(candidate) for candidate in candidates]
    rows = [
        trial_row(
            candidate,
            result,
            hand,
            params_sha256,
            trials.penetration(result) if job.penetration else None,
        )
        for candidate, result in zip(candidates, results, strict=True)
    ]
    schema = arrow_schema(SCHEMA_NAME).with_metadata({CACHE_KEY_METADATA: key.encode()})
    with atomic_path(target) as tmp:
        pq.write_table(pa.Table.from_pylist(rows, schema=schema), tmp, compression="zstd")
    return ChunkOutcome(
        chunk.object_id,
        chunk.start,
        chunk.stop,
        len(rows),
        sum(r["success"] for r in rows),
        sum(r["sim_steps"] for r in rows),
        False,
        time.perf_counter() - begin,
        time.process_time() - begin_cpu,
    )


def merge_chunks(job: SimulateJob, object_key: str, ranges: list[tuple[int, int]]) -> Path:
    """Concatenate an object's chunks into ``trials/<object_id>.parquet``; drop the chunks."""
    schema = arrow_schema(SCHEMA_NAME)
    parts = []
    for start, stop in ranges:
        path = chunk_path(job.out_dir, job.object_id, start, stop)
        if read_cache_key(path) != chunk_key(object_key, start, stop):
            raise RuntimeError(f"{path}: chunk missing or stale at merge time")
        parts.append(pq.read_table(path).cast(schema))
    merged = pa.concat_tables(parts) if parts else schema.empty_table()
    merged = merged.combine_chunks().replace_schema_metadata(
        {CACHE_KEY_METADATA: object_key.encode()}
    )
    target = Path(job.out_dir) / f"{job.object_id}.parquet"
    with atomic_path(target) as tmp:
        pq.write_table(merged, tmp, compression="zstd")
    remove_chunks(job.out_dir, job.object_id)
    return target


def remove_chunks(out_dir: Path, object_id: str) -> None:
    """Remove an object's chunk folder (merged, or left stale by another config)."""
    shutil.rmtree(chunks_dir(out_dir, object_id), ignore_errors=True)


def remove_empty_chunks_dir(out_dir: Path) -> None:
    """Remove ``trials/chunks`` once nothing is left in it (only after the stage's tasks)."""
    try:
        (Path(out_dir) / CHUNKS_DIR).rmdir()
    except OSError:  # absent, or chunks of unfinished objects remain for a resume
        pass


@dataclass
class ChunkedRun:
    """Per object of a chunked run: its finished chunks, or the first error of one."""

    chunks: dict[int, list[ChunkOutcome]]
    errors: dict[int, str]


def run_chunked(
    objects: list[tuple[SimulateJob, str, int]],
    executor: Executor | None,
    chunk_size: int | None,
    show_progress: bool = False,
    already_done: int = 0,
) -> ChunkedRun:
    """Simulate ``(job, object_key, n_candidates)`` objects as chunks; merge each when done.

    ``chunk_size`` None chooses ``default_chunk_size`` per object. The progress bar counts
    trials, ``already_done`` of them cached before.

    A chunk's failure fails its object (its other chunks still run and stay on disk for a
    resume); the object is merged as soon as its last chunk is in, so a run killed later
    keeps every finished object.
    """
    tasks: list[SimulateChunk] = []
    owner: list[int] = []
    remaining: dict[int, int] = {}
    for index, (job, key, n_candidates) in enumerate(objects):
        ranges = chunk_ranges(n_candidates, chunk_size or default_chunk_size(n_candidates))
        tasks += [SimulateChunk(job, key, start, stop) for start, stop in ranges]
        owner += [index] * len(ranges)
        remaining[index] = len(ranges)
    run = ChunkedRun({i: [] for i in remaining}, {})
    for index in [i for i, count in remaining.items() if count == 0]:
        merge_chunks(objects[index][0], objects[index][1], [])  # no candidates: empty file

    def collect(result: TaskResult[ChunkOutcome]) -> None:
        index = owner[result.index]
        remaining[index] -= 1
        if result.ok and result.value is not None:
            run.chunks[index].append(result.value)
        else:
            run.errors.setdefault(index, result.error or "unknown error")
        if remaining[index] == 0 and index not in run.errors:
            job, key, _ = objects[index]
            ranges = sorted((c.start, c.stop) for c in run.chunks[index])
            try:
                merge_chunks(job, key, ranges)
            except (OSError, RuntimeError, pa.ArrowException) as error:
                run.errors[index] = describe_exception(error)

    run_tasks(
        simulate_chunk,
        tasks,
        executor,
        "simulate",
        show_progress,
        weight=lambda task: task.stop - task.start,
        unit="trials",
        already_done=already_done,
        on_result=collect,
    )
    return run
