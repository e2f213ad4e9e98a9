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
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from graspdata.config import PipelineConfig, parse_config
from graspdata.release.layout import DEFAULT_RELEASES_DIR
from graspdata.runs.log import read_events, run_logs
from graspdata.stage import LastRun, StageStatus, StatusContext, get_stage
from graspdata.stages import STAGE_READS
from graspdata.workdir import RESOLVED_CONFIG

__all__ = ["LastRun", "StageStatus", "last_run", "status_json", "workdir_status"]


# The stages that publish: the releases folder status looks in is the one the newest run
# of one of them used (a later `graspdata sample` logs the default ./releases).
PUBLISHING_STAGES = frozenset({"release", "cornell", "tactile"})


@dataclass
class _Log:
    """One run log, read: what it ran, ended, failed and published."""

    listed: set[str]
    started: set[str]
    ended: set[str]
    failed: dict[str, dict[str, str]]
    release: Path | None
    releases_dir: Path | None
    is_ended: bool


def _read_log(path: Path) -> _Log:
    log = _Log(set(), set(), set(), {}, None, None, False)
    for event in read_events(path):
        kind = event["event"]
        if kind == "run_start":
            log.listed.update(event.get("stages") or ())
            if event.get("releases_dir"):
                log.releases_dir = Path(event["releases_dir"])
        elif kind == "stage_start":
            log.started.add(event["stage"])
        elif kind == "task" and not event.get("ok", True):
            log.failed.setdefault(event["stage"], {})[event.get("object_id", "?")] = event.get(
                "error", ""
            )
        elif kind == "stage_end":
            log.ended.add(event["stage"])
            if event.get("release_path"):
                log.release = Path(event["release_path"])
        elif kind == "run_end":
            log.is_ended = True
    return log


def last_run(workdir: Path) -> LastRun:
    """The newest ``logs/run-<n>.jsonl`` (an empty record when there is none), completed
    by older logs where a later single-stage command did not run a stage again: each
    stage's failures are those of the newest log that started it, and the releases are
    where the newest run of a publishing stage put them."""
    logs = run_logs(workdir)
    if not logs:
        return LastRun(None, False, frozenset(), {}, None)
    newest = _read_log(logs[-1])
    failed = dict(newest.failed)
    seen = set(newest.started)
    unfinished = newest.started - newest.ended
    # the release: the one the newest log that ran the release stage published (none when
    # that run failed to), not an older run's
    release, release_known = newest.release, "release" in newest.started
    releases_dir = None
    if newest.listed & PUBLISHING_STAGES or not newest.listed:
        releases_dir = newest.releases_dir
    for path in reversed(logs[:-1]):
        if releases_dir is not None and release_known and not (set(STAGE_READS) - seen):
            break
        older = _read_log(path)
        for stage in older.started - seen:
            if stage in older.failed:
                failed[stage] = older.failed[stage]
            if stage not in older.ended:
                unfinished.add(stage)
        seen |= older.started
        if releases_dir is None and older.listed & PUBLISHING_STAGES:
            releases_dir = older.releases_dir
        if not release_known and "release" in older.started:
            release, release_known = older.release, True
    return LastRun(
        logs[-1],
        newest.is_ended,
        frozenset(newest.ended),
        failed,
        release,
        frozenset(newest.started),
        releases_dir,
        frozenset(unfinished),
    )


def load_resolved(workdir: Path) -> PipelineConfig | None:
    """The config of the last ``graspdata run`` on this workdir, if any."""
    path = Path(workdir) / RESOLVED_CONFIG
    if not path.is_file():
        return None
    return parse_config(json.loads(path.read_text()), origin=str(path))


def workdir_status(workdir: Path, releases_dir: Path | None = None) -> list[StageStatus]:
    """Every stage of the last run's config, in order (objects only without a config).

    Each stage reads its own status from the files (``Stage.status``). Releases are
    looked for in ``releases_dir``, else where the last run published, else ./releases."""
    workdir = Path(workdir)
    run = last_run(workdir)
    if releases_dir is not None:  # the folder asked for, not the one the log names
        run = replace(run, release_path=None)
    releases_dir = releases_dir or run.releases_dir or DEFAULT_RELEASES_DIR
    config = load_resolved(workdir)
    if config is None:
        from graspdata.objects.stage import objects_status

        return [objects_status(workdir, run)]
    context = StatusContext(workdir, config, run, releases_dir)
    statuses: dict[str, StageStatus] = {}
    for stage in config.pipeline.stages:
        status = _after_inputs(get_stage(stage).status(context), statuses)
        statuses[stage] = _after_stopped_run(status, run)
    return list(statuses.values())


def _after_stopped_run(status: StageStatus, run: LastRun) -> StageStatus:
    """A stage its newest run stopped in is not done, whatever its files say: a refused
    publish leaves the earlier release in place, which looks published."""
    if status.state != "done" or status.stage not in run.stages_unfinished:
        return status
    return _held_back(status, "its last run stopped in it (an error or an interrupt)")


def _after_inputs(status: StageStatus, earlier: dict[str, StageStatus]) -> StageStatus:
    """A stage is not done while a stage it reads is not: it has more to do once that is.

    Its own files may look complete (no objects yet means no candidates to sample), but a
    rerun would do more work.
    """
    if status.state != "done":
        return status
    for read in STAGE_READS.get(status.stage, ()):
        if read in earlier and earlier[read].state != "done":
            return _held_back(status, f"waits for {read} ({earlier[read].state})")
    return status


def _held_back(status: StageStatus, why: str) -> StageStatus:
    """``status`` of a stage whose files look done but that is held back, as pending.

    Its counts say so too: none of its items is final until what holds it back is done,
    so its done items count as pending (a rerun keeps those whose key still matches; the
    detail keeps what the files hold).
    """
    detail = f"{why}; {status.detail}" if status.detail else why
    pending = status.pending + status.done
    return replace(status, state="pending", done=0, pending=pending, detail=detail)


def status_json(workdir: Path, releases_dir: Path | None = None) -> dict[str, Any]:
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
