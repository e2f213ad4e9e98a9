"""``graspdata status WORKDIR``: per stage, what is done, pending, stale and failed.

Why from the files and not only from the log: the files are the truth a rerun resumes
from. Each stage's outputs carry the cache key of their inputs, so the expected key can
be recomputed from the last run's resolved config (``pipeline.resolved.json``) and
compared: an output with the expected key is done, one with another key is stale (a
rerun redoes it), a missing one is pending. The last run log adds what files cannot
tell: which tasks failed in that run, whether it was interrupted, and where the release
was published.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.config import PipelineConfig, parse_config
from graspdata.runs.log import read_events, run_logs

RESOLVED_CONFIG = "pipeline.resolved.json"


@dataclass(frozen=True)
class StageStatus:
    """One stage of a workdir: ``state`` is done, partial, pending, stale or failed."""

    stage: str
    state: str
    done: int = 0
    pending: int = 0
    stale: int = 0
    failed: int = 0
    detail: str = ""


@dataclass(frozen=True)
class LastRun:
    """What the newest run log says: finished stages, failed tasks, the release."""

    path: Path | None
    ended: bool
    stages_ended: frozenset[str]
    failed: dict[str, dict[str, str]]  # stage -> object_id -> error
    release_path: Path | None


def last_run(workdir: Path) -> LastRun:
    """Read the newest ``logs/run-<n>.jsonl`` (an empty record when there is none)."""
    logs = run_logs(workdir)
    if not logs:
        return LastRun(None, False, frozenset(), {}, None)
    events = read_events(logs[-1])
    failed: dict[str, dict[str, str]] = {}
    ended: set[str] = set()
    release: Path | None = None
    for event in events:
        if event["event"] == "task" and not event.get("ok", True):
            failed.setdefault(event["stage"], {})[event.get("object_id", "?")] = event.get(
                "error", ""
            )
        elif event["event"] == "stage_end":
            ended.add(event["stage"])
            if event.get("release_path"):
                release = Path(event["release_path"])
    is_ended = any(e["event"] == "run_end" for e in events)
    return LastRun(logs[-1], is_ended, frozenset(ended), failed, release)


def load_resolved(workdir: Path) -> PipelineConfig | None:
    """The config of the last ``graspdata run`` on this workdir, if any."""
    path = Path(workdir) / RESOLVED_CONFIG
    if not path.is_file():
        return None
    return parse_config(json.loads(path.read_text()), origin=str(path))


def _rows(path: Path) -> int:
    return pq.ParquetFile(path).metadata.num_rows


def _objects_status(workdir: Path, run: LastRun) -> StageStatus:
    from graspdata.objects.table import read_records

    records = read_records(workdir)
    interrupted = "objects" not in run.stages_ended and run.path is not None
    if not records:
        return StageStatus("objects", "pending", detail="no object table yet")
    rejected = [r["object_id"] for r in records if r["status"] == "rejected"]
    detail = f"{len(records)} objects in the table"
    if rejected:
        detail += "; rejected: " + ", ".join(rejected)
    if interrupted:
        detail += "; the last run stopped inside this stage"
    state = "partial" if interrupted else ("failed" if len(rejected) == len(records) else "done")
    return StageStatus("objects", state, len(records) - len(rejected), 0, 0, len(rejected), detail)


def _combine(done: int, pending: int, stale: int, failed: int) -> str:
    """A stage's state from its per-object counts."""
    if failed and not pending and not stale:
        return "failed"
    if pending or stale:
        return "partial" if done else ("stale" if stale and not pending else "pending")
    return "done"


def _sample_status(workdir: Path, config: PipelineConfig, run: LastRun) -> StageStatus:
    from graspdata.hands import get_hand
    from graspdata.objects.table import objects_dir, read_records
    from graspdata.sampling.stage import SampleJob, candidates_dir, read_cache_key, sample_cache_key

    assert config.sample is not None
    hand = get_hand(config.sample.hand)
    failed_ids = run.failed.get("sample", {})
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
        if path.is_file() and read_cache_key(path) == sample_cache_key(job, hand.model_sha256):
            done += 1
            rows += _rows(path)
        elif object_id in failed_ids:
            failed += 1
        elif path.is_file():
            stale += 1
        else:
            pending += 1
    expected = (done + pending + stale + failed) * config.sample.candidates_per_object
    detail = f"candidates {rows}/{expected}"
    state = _combine(done, pending, stale, failed)
    return StageStatus("sample", state, done, pending, stale, failed, detail)


def _simulate_status(workdir: Path, config: PipelineConfig, run: LastRun) -> StageStatus:
    from graspdata.hands import DEFAULT_HAND, get_hand
    from graspdata.objects.table import objects_dir, read_records
    from graspdata.sampling.stage import candidates_dir, read_cache_key
    from graspdata.sim.chunks import chunk_key, chunks_dir
    from graspdata.sim.stage import SimulateJob, simulate_cache_key, trials_dir

    assert config.simulate is not None
    hand = get_hand(config.sample.hand if config.sample is not None else DEFAULT_HAND)
    params = config.simulate.sim_params()
    failed_ids = run.failed.get("simulate", {})
    done = pending = stale = failed = present = expected = 0
    for record in read_records(workdir):
        object_id = record["object_id"]
        candidates = candidates_dir(workdir) / f"{object_id}.parquet"
        if record["status"] == "rejected" or not candidates.is_file():
            continue
        job = SimulateJob(
            object_id,
            objects_dir(workdir) / object_id,
            candidates,
            hand.name,
            params,
            config.simulate.penetration,
            trials_dir(workdir),
        )
        key = simulate_cache_key(job, hand)
        expected += _rows(candidates)
        path = trials_dir(workdir) / f"{object_id}.parquet"
        if path.is_file() and read_cache_key(path) == key:
            done += 1
            present += _rows(path)
            continue
        chunk_rows = 0
        folder = chunks_dir(trials_dir(workdir), object_id)
        for chunk in sorted(folder.glob("*.parquet")) if folder.is_dir() else []:
            start, stop = (int(x) for x in chunk.stem.split("-"))
            if read_cache_key(chunk) == chunk_key(key, start, stop):
                chunk_rows += _rows(chunk)
        present += chunk_rows
        if object_id in failed_ids:
            failed += 1
        elif path.is_file() and not chunk_rows:
            stale += 1
        else:
            pending += 1
    detail = f"trials {present}/{expected}"
    state = _combine(done, pending, stale, failed)
    return StageStatus("simulate", state, done, pending, stale, failed, detail)


def _dataset_status(workdir: Path, config: PipelineConfig, stage: str) -> StageStatus:
    from graspdata.release.inputs import dataset_stage_key, table_key
    from graspdata.release.plan import split_settings
    from graspdata.release.stage import (
        FILTER_TABLE,
        SPLITS_TABLE,
        dataset_dir,
        with_recorded_settings,
    )

    config = with_recorded_settings(workdir, config)
    path = dataset_dir(workdir) / (FILTER_TABLE if stage == "filter" else SPLITS_TABLE)
    if not path.is_file():
        return StageStatus(stage, "pending", pending=1, detail=f"no {path.name} yet")
    key = dataset_stage_key(workdir, config, split_settings(config), stage)
    if table_key(path) != key:
        return StageStatus(stage, "stale", stale=1, detail=f"{path.name} predates its inputs")
    if stage == "filter":
        kept = pq.read_table(path, columns=["kept"]).column("kept").to_pylist()
        return StageStatus(stage, "done", 1, detail=f"kept {sum(kept)} of {len(kept)} objects")
    return StageStatus(stage, "done", 1, detail=f"{_rows(path)} grasps assigned")


def _release_status(
    workdir: Path, config: PipelineConfig, run: LastRun, releases_dir: Path
) -> StageStatus:
    from graspdata.atomic import sha256_file
    from graspdata.release.layout import MANIFEST, release_dir
    from graspdata.release.plan import effective_config

    release = effective_config(config).release
    assert release is not None
    name = release.name or config.pipeline.name
    target = run.release_path or release_dir(releases_dir, name, release.version)
    manifest = Path(target) / MANIFEST
    if manifest.is_file():
        detail = f"published {target} (sha256 {sha256_file(manifest)[:12]})"
        return StageStatus("release", "done", 1, detail=detail)
    return StageStatus("release", "pending", pending=1, detail=f"{target} not published")


def _cornell_status(workdir: Path, config: PipelineConfig) -> StageStatus:
    from graspdata.cornell.stage import cornell_benchmarks_dir, cornell_data_dir
    from graspdata.cornell.synth import (
        SynthSettings,
        read_manifest,
        synthesis_key,
        synthesis_objects,
    )

    assert config.cornell is not None
    seed = config.cornell.seed if config.cornell.seed is not None else config.pipeline.seed
    manifest = read_manifest(cornell_data_dir(workdir))
    if manifest is None:
        return StageStatus("cornell", "pending", pending=1, detail="no synthesized data yet")
    key = synthesis_key(synthesis_objects(workdir), config.cornell.images, seed, SynthSettings())
    if manifest.get("synthesis_key") != key:
        return StageStatus("cornell", "stale", stale=1, detail="data predates its inputs")
    built = [b for b in config.cornell.benchmarks if (cornell_benchmarks_dir(workdir) / b).is_dir()]
    missing = len(config.cornell.benchmarks) - len(built)
    detail = f"{manifest['images_written']} images; benchmarks {len(built)}/{len(built) + missing}"
    return StageStatus("cornell", "partial" if missing else "done", 1, missing, detail=detail)


def workdir_status(workdir: Path, releases_dir: Path = Path("releases")) -> list[StageStatus]:
    """Every stage of the last run's config, in order (objects only without a config)."""
    workdir = Path(workdir)
    run = last_run(workdir)
    config = load_resolved(workdir)
    stages = list(config.pipeline.stages) if config is not None else ["objects"]
    statuses = []
    for stage in stages:
        if stage == "objects":
            status = _objects_status(workdir, run)
        elif config is None:
            continue
        elif stage == "sample":
            status = _sample_status(workdir, config, run)
        elif stage == "simulate":
            status = _simulate_status(workdir, config, run)
        elif stage in ("filter", "split"):
            status = _dataset_status(workdir, config, stage)
        elif stage == "release":
            status = _release_status(workdir, config, run, releases_dir)
        elif stage == "cornell":
            status = _cornell_status(workdir, config)
        else:  # a stage this module does not inspect: report what the log says
            state = "done" if stage in run.stages_ended else "pending"
            status = StageStatus(stage, state, detail="from the run log")
        statuses.append(status)
    return statuses


def status_json(workdir: Path, releases_dir: Path = Path("releases")) -> dict[str, Any]:
    """The status as JSON-able data (``graspdata status --json``)."""
    run = last_run(workdir)
    return {
        "workdir": str(workdir),
        "last_run": {
            "log": str(run.path) if run.path else None,
            "finished": run.ended,
            "failed": run.failed,
        },
        "stages": [asdict(s) for s in workdir_status(workdir, releases_dir)],
    }
