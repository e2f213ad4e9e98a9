"""The object stage: enumerate sets, process every object in parallel, write the table."""

from __future__ import annotations

import json
import logging
import time
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from graspdata.atomic import sha256_file
from graspdata.config import FOLDER_SOURCES, ObjectSetConfig, ObjectsStageConfig
from graspdata.executors import Executor
from graspdata.objects import folders
from graspdata.objects.processing import (
    META_NAME,
    ObjectJob,
    ObjectOutcome,
    empty_record,
    process_object,
)
from graspdata.objects.sources import ObjectSource
from graspdata.objects.table import read_records, write_table
from graspdata.stage import (
    LastRun,
    Stage,
    StageContext,
    StageInputError,
    StageLine,
    StageStatus,
    StatusContext,
    combine_counts,
)
from graspdata.tasks import run_tasks
from graspdata.workdir import decompositions_dir, objects_dir, sources_cache_dir

log = logging.getLogger(__name__)


@dataclass
class ObjectStageSummary:
    """What a run of the object stage did."""

    records: list[dict[str, Any]] = field(default_factory=list)
    cache_hits: int = 0
    # Objects built again whose hulls came from the decomposition cache (no coacd run).
    hulls_cached: int = 0
    seconds: float = 0.0
    table: Path | None = None
    # Objects whose task failed (a worker died, an OSError): rows of status rejected with
    # the error, but not a verdict on the mesh; a rerun processes them again.
    failures: dict[str, str] = field(default_factory=dict)

    @property
    def status_counts(self) -> Counter[str]:
        return Counter(r["status"] for r in self.records)

    @property
    def rejected(self) -> int:
        return self.status_counts["rejected"]


def enumerate_set(
    set_config: ObjectSetConfig, seed: int, cache_dir: Path | None = None
) -> list[ObjectSource]:
    """The sources one configured set stands for; a folder or scales file that cannot be
    read is an ``ObjectSetError`` (one line, before any object is built). ``cache_dir``
    keeps the egad-like search's result (``graspdata.objects.source_cache``)."""
    try:
        return _enumerate_set(set_config, seed, cache_dir)
    except (OSError, ValueError) as error:
        if set_config.source not in FOLDER_SOURCES:
            raise
        raise ObjectSetError(str(error)) from None


def _enumerate_set(
    set_config: ObjectSetConfig, seed: int, cache_dir: Path | None
) -> list[ObjectSource]:
    set_seed = set_config.seed if set_config.seed is not None else seed
    if set_config.source == "ycb-like":
        from graspdata.objects import ycb_like

        sources = ycb_like.enumerate_sources(set_config.count or 12, set_seed)
    elif set_config.source == "egad-like":
        from graspdata.objects.source_cache import egad_like_sources

        sources = egad_like_sources(set_config.count, set_seed, set_config.cells, cache_dir)
    elif set_config.source == "ycb-dir":
        sources = folders.enumerate_ycb_dir(set_config.path)
    elif set_config.source == "egad-dir":
        sources = folders.enumerate_egad_dir(set_config.path)
    else:
        sources = folders.enumerate_mesh_dir(set_config.path)
    if set_config.mass_kg is not None:
        sources = [replace(s, mass_kg=set_config.mass_kg) for s in sources]
    if set_config.scale is not None:
        sources = [replace(s, scale=set_config.scale) for s in sources]
    if set_config.scales is not None:
        assert set_config.path is not None  # scales are for folder sources (config checks)
        table = folders.read_scales(set_config.scales)
        sources = folders.apply_scales(
            sources, Path(set_config.path), table, str(set_config.scales)
        )
    if set_config.count is not None and set_config.source not in ("ycb-like", "egad-like"):
        sources = sources[: set_config.count]
    return sources


class ObjectSetError(StageInputError):
    """Configured object sets that cannot be built together (one line, names the files)."""


def enumerate_sets(
    config: ObjectsStageConfig, seed: int, cache_dir: Path | None = None
) -> list[ObjectSource]:
    """All sources of a stage config; object ids must be unique across sets."""
    sources = [s for one in config.sets for s in enumerate_set(one, seed, cache_dir)]
    duplicates = [oid for oid, n in Counter(s.object_id for s in sources).items() if n > 1]
    if duplicates:
        clashes = "; ".join(
            f"{oid!r} from " + ", ".join(s.source_path for s in sources if s.object_id == oid)
            for oid in sorted(duplicates)[:3]
        )
        more = f" (and {len(duplicates) - 3} more ids)" if len(duplicates) > 3 else ""
        raise ObjectSetError(
            f"object ids appear more than once: {clashes}{more}; an id comes from the file's "
            "path inside its folder (mesh-dir), its folder's name (ycb-dir) or its name "
            "(egad-dir): rename one, or build the sets into separate workdirs"
        )
    return sources


def _merged_rows(
    existing: list[dict[str, Any]],
    new: list[dict[str, Any]],
    config: ObjectsStageConfig,
) -> list[dict[str, Any]]:
    """The table after ``graspdata objects build`` adds ``config``'s sets to a workdir.

    Rows of other sets stay. A folder set stands for what the folder holds now: its
    earlier rows whose file is no longer built (deleted, or past ``count``) go.
    """
    roots = [(s.source, Path(s.path).resolve()) for s in config.sets if s.source in FOLDER_SOURCES]
    new_ids = {r["object_id"] for r in new}

    def from_these_folders(row: dict[str, Any]) -> bool:
        path = Path(row["source_path"]).resolve()
        return any(row["source"] == kind and path.is_relative_to(root) for kind, root in roots)

    kept, gone = [], []
    for row in existing:
        if row["object_id"] in new_ids:
            continue
        (gone if from_these_folders(row) else kept).append(row)
    if gone:
        log.warning(
            "objects: %d object(s) whose files are no longer in the set left the table: %s",
            len(gone),
            ", ".join(r["object_id"] for r in gone[:5]) + (" …" if len(gone) > 5 else ""),
        )
    return kept + new


def _refuse_replacing_other_files(
    existing: list[dict[str, Any]], sources: list[ObjectSource]
) -> None:
    """Refuse to build over an object of the same id that another, existing file made.

    Two folders can give the same id (``mA/box.stl`` and ``mB/box.stl`` are both
    ``mesh_box``); building the second into the workdir would replace the first's
    object without a word. A file that moved (the old path is gone) or a copy with the
    same bytes replaces its row.
    """
    by_id = {row["object_id"]: row for row in existing}
    built_here = {Path(s.source_path).resolve() for s in sources}
    clashes = []
    for source in sources:
        row = by_id.get(source.object_id)
        if row is None or row["source_path"] == source.source_path:
            continue
        old, new = Path(row["source_path"]), Path(source.source_path)
        if not (old.is_file() and new.is_file()) or old.resolve() == new.resolve():
            continue
        if old.resolve() in built_here:  # still built, under another id (part.obj beside
            log.warning(  # part.stl moves the plain id): the same folder, told apart
                "objects: %s now stands for %s (%s is built under another id)",
                source.object_id,
                new,
                old,
            )
            continue
        if row["source_sha256"] != sha256_file(new):
            clashes.append(f"{source.object_id!r} ({old} in the workdir, {new} here)")
    if clashes:
        more = f" and {len(clashes) - 3} more" if len(clashes) > 3 else ""
        raise ObjectSetError(
            f"objects already in the workdir came from other files: {'; '.join(clashes[:3])}"
            f"{more}; building would replace them. Rename the files, or use another workdir"
        )


def build_objects(
    workdir: Path,
    config: ObjectsStageConfig,
    seed: int = 0,
    executor: Executor | None = None,
    merge: bool = False,
    show_progress: bool = False,
) -> ObjectStageSummary:
    """Process every object of ``config`` and write the object table.

    With ``merge`` the table keeps rows of other objects already in the workdir
    (``graspdata objects build`` adding a set); without it the table holds
    exactly this config's objects (``graspdata run``).
    """
    start = time.perf_counter()
    sources = enumerate_sets(config, seed, sources_cache_dir(workdir))
    out_dir = objects_dir(workdir)
    out_dir.mkdir(parents=True, exist_ok=True)
    existing = read_records(workdir) if merge else []
    _refuse_replacing_other_files(existing, sources)
    hull_cache = decompositions_dir(workdir)
    jobs = [ObjectJob(s, config.processing, out_dir, hull_cache) for s in sources]
    results = run_tasks(process_object, jobs, executor, "objects", show_progress)
    outcomes: dict[int, ObjectOutcome] = dict(results.values)
    failures = {}
    for index, error in results.errors.items():  # infrastructure failure: a rejected row
        outcomes[index] = _failed_outcome(sources[index], error)
        failures[sources[index].object_id] = error
    for index in sorted(outcomes):
        _log_outcome(outcomes[index])
    summary = ObjectStageSummary(failures=failures)
    summary.records = [outcomes[i].record for i in range(len(jobs))]
    summary.cache_hits = sum(o.cache_hit for o in outcomes.values())
    summary.hulls_cached = sum(o.hulls_cached for o in outcomes.values())
    rows = _merged_rows(existing, summary.records, config) if merge else summary.records
    summary.table = write_table(workdir, rows)
    summary.seconds = time.perf_counter() - start
    return summary


def _failed_outcome(source: ObjectSource, error: str) -> ObjectOutcome:
    record = empty_record(source)
    record["error"] = error
    return ObjectOutcome(record, cache_hit=False, seconds={})


def _log_outcome(outcome: ObjectOutcome) -> None:
    record = outcome.record
    if record["status"] == "rejected":
        log.warning(
            "rejected %s (%s): %s", record["object_id"], record["source_path"], record["error"]
        )
    elif record["status"] == "repaired":
        log.info("repaired %s: %s", record["object_id"], record["error"])


def _run(ctx: StageContext) -> ObjectStageSummary:
    """The object stage of ``graspdata run``: this config's objects, exactly."""
    assert ctx.config.objects is not None
    summary = build_objects(
        ctx.workdir,
        ctx.config.objects,
        seed=ctx.config.pipeline.seed,
        executor=ctx.executor,
        merge=bool(ctx.options.get("merge", False)),
        show_progress=ctx.show_progress,
    )
    counts = summary.status_counts
    log.info(
        "objects: %d ok, %d repaired, %d rejected (%d cached, %d rebuilt on cached hulls) -> %s",
        counts["ok"],
        counts["repaired"],
        counts["rejected"],
        summary.cache_hits,
        summary.hulls_cached,
        summary.table,
    )
    return summary


def _line(summary: ObjectStageSummary, seconds: float) -> StageLine:
    counts = summary.status_counts
    detail = f"{counts['ok']} ok, {counts['repaired']} repaired, {counts['rejected']} rejected"
    if summary.hulls_cached:
        detail += f"; {summary.hulls_cached} rebuilt on cached hulls"
    return StageLine(
        "objects",
        seconds,
        f"{len(summary.records)} objects",
        summary.cache_hits,
        len(summary.failures),
        detail,
        facts={"failures": dict(summary.failures), "hulls_cached": summary.hulls_cached},
    )


def _status(ctx: StatusContext) -> StageStatus:
    """The table's state, or how far a build got when configured objects are not in it."""
    status = objects_status(ctx.workdir, ctx.run)
    finished = "objects" in ctx.run.stages_ended and not ctx.run.interrupted_in("objects")
    if ctx.config.objects is None or (finished and status.state != "pending"):
        return status  # the table is the finished stage's output: no need to enumerate
    try:
        sources = enumerate_sets(
            ctx.config.objects, ctx.config.pipeline.seed, sources_cache_dir(ctx.workdir)
        )
        wanted = [s.object_id for s in sources]
    except (OSError, ValueError):  # the run itself reports a config it cannot enumerate
        return status
    in_table = {r["object_id"] for r in read_records(ctx.workdir)}
    missing = [oid for oid in wanted if oid not in in_table]
    if not missing:
        return status
    folders = objects_dir(ctx.workdir)
    built = sum((folders / oid / META_NAME).is_file() for oid in missing)
    done = len(wanted) - len(missing) + built
    detail = (
        f"{done} of {len(wanted)} configured objects built; the table lists them once the "
        "stage ends"
    )
    return StageStatus(
        "objects", "partial" if done else "pending", done, len(wanted) - done, 0, 0, detail
    )


def _folder_state(folder: Path, record: dict[str, Any]) -> str:
    """``done``, ``pending`` (the folder, or a file its ``meta.json`` lists, is missing) or
    ``stale`` (its ``meta.json`` is unreadable or another build's): what a rerun would find.

    Existence checks and one small JSON file: the rerun hashes the files, status does not.
    """
    if record["status"] == "rejected" and record["cache_key"] is None:
        return "done"  # its source could not be read: no folder was written
    try:
        meta = json.loads((folder / META_NAME).read_text())
    except FileNotFoundError:
        return "pending"
    except (OSError, json.JSONDecodeError):
        return "stale"
    if (
        not isinstance(meta, dict)
        or (meta.get("record") or {}).get("cache_key") != record["cache_key"]
    ):
        return "stale"
    if any(not (folder / name).is_file() for name in meta.get("files") or {}):
        return "pending"
    return "done"


def objects_status(workdir: Path, run: LastRun) -> StageStatus:
    """The object table's state (needs no config: ``graspdata objects build`` has none).

    A row counts as done only while its folder is there: a deleted folder (or a file of
    one) is built again by the next run, so it is pending, not done.
    """
    records = read_records(workdir)
    interrupted = run.interrupted_in("objects")
    if not records:
        return StageStatus("objects", "pending", detail="no object table yet")
    built = objects_dir(workdir)
    states = {r["object_id"]: _folder_state(built / r["object_id"], r) for r in records}
    rejected = [r["object_id"] for r in records if r["status"] == "rejected"]
    present = [oid for oid, state in states.items() if state == "done"]
    failed = len(set(present) & set(rejected))
    done = len(present) - failed
    pending = sum(state == "pending" for state in states.values())
    stale = sum(state == "stale" for state in states.values())
    detail = f"{len(records)} objects in the table"
    if rejected:
        detail += "; rejected: " + ", ".join(rejected)
    if pending or stale:
        lost = [oid for oid, state in states.items() if state != "done"]
        shown = ", ".join(lost[:5]) + (" …" if len(lost) > 5 else "")
        detail += f"; not built in {built}: {shown} (a rerun builds them)"
    if interrupted:
        detail += "; the last run stopped inside this stage"
        state = "partial"
    elif pending or stale:
        state = combine_counts(done, pending, stale, 0)
    else:
        state = "failed" if failed == len(records) else "done"
    return StageStatus("objects", state, done, pending, stale, failed, detail)


STAGE = Stage("objects", _run, _line, _status)
