"""The runner: run the stages a pipeline config lists, in order, on one workdir.

It sits above every stage and owns what they share: the workdir lock, the run log,
the executor (stages receive one, they never make their own), the spinner of stages
without a bar of their own, failure records and the end-of-run summary. A stage that
reads the output of a stage with failed tasks is not run (``PipelineSummary.skipped``).
Which stages exist and what each does come from the registry (``graspdata.stages``);
this module names none of them.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from graspdata import __version__
from graspdata.atomic import remove_stale_temporaries, sha256_json, write_json_atomic
from graspdata.config import PipelineConfig
from graspdata.console import console, styled
from graspdata.executors import describe_exception, make_executor
from graspdata.release.layout import DEFAULT_DATA_CARDS_DIR, DEFAULT_RELEASES_DIR
from graspdata.runs.lock import LOCK_NAME, workdir_lock
from graspdata.runs.log import ObservedExecutor, RunLog
from graspdata.runs.signals import signal_of
from graspdata.runs.summary import PipelineSummary, stage_line
from graspdata.stage import StageContext, StageInputError, get_stage
from graspdata.stages import STAGE_READS
from graspdata.workdir import RESOLVED_CONFIG, stage_folders

__all__ = ["PipelineSummary", "releases_folder", "run_pipeline"]

log = logging.getLogger(__name__)


def releases_folder(config: PipelineConfig, given: Path | None = None) -> Path:
    """Where releases go: ``given`` (``--releases``), the config's ``[release] dir``, or
    ``./releases`` of the current folder."""
    if given is not None:
        return Path(given)
    if config.release is not None and config.release.dir is not None:
        return config.release.dir
    return DEFAULT_RELEASES_DIR


def run_pipeline(
    config: PipelineConfig,
    workdir: Path,
    workers: int | None = None,
    executor_kind: str = "local",
    show_progress: bool = True,
    releases_dir: Path | None = None,
    data_cards_dir: Path | None = DEFAULT_DATA_CARDS_DIR,
    address: str | None = None,
    chunk_size: int | None = None,
    stages: Sequence[str] | None = None,
    options: Mapping[str, Any] | None = None,
) -> PipelineSummary:
    """Run every listed stage (or only ``stages``); the resolved config is saved.

    The release stage publishes into ``releases_dir`` (default: the config's ``[release]
    dir``, else ``./releases``) and copies its data card into ``data_cards_dir`` (both
    relative to the current folder unless absolute). Every run holds the workdir's lock
    and writes ``WORKDIR/logs/run-<n>.jsonl``; ``executor_kind`` ``ray`` (with
    ``address``) runs the per-object tasks on Ray, ``chunk_size`` is the candidates per
    simulation task (default: per object, ``graspdata.sim.chunks``). Neither changes a
    byte of the outputs. With ``stages`` (a single-stage command) the workdir's resolved
    config is left as the last ``graspdata run`` wrote it; ``options`` reach the stages
    (``StageContext.options``).
    """
    workdir = Path(workdir)
    if address is not None:  # a cluster's workers run in its own folder, not this one
        workdir = workdir.absolute()
    try:
        workdir.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise StageInputError(f"{workdir}: the workdir is a file, not a folder") from None
    releases_dir = releases_folder(config, releases_dir)
    selected = list(config.pipeline.stages if stages is None else stages)
    for name in selected:  # a bad hand folder is found now, not after the object stage
        preflight = get_stage(name).preflight
        if preflight is not None:
            preflight(config)
    summary = PipelineSummary()
    with workdir_lock(workdir), RunLog.create(workdir) as runlog:
        leftovers = remove_stale_temporaries(stage_folders(workdir), LOCK_NAME)  # a killed run's
        if leftovers:
            log.info(
                "removed %d temporary file(s) a killed run left in %s", len(leftovers), workdir
            )
        if stages is None:
            write_json_atomic(workdir / RESOLVED_CONFIG, config.resolved())
        runlog.event(
            "run_start",
            pipeline=config.pipeline.name,
            stages=selected,
            config_sha256=sha256_json(config.resolved()),
            executor=executor_kind,
            address=address,
            workers=workers,
            chunk_size=chunk_size,
            releases_dir=str(Path(releases_dir).resolve()),
            graspdata_version=__version__,
            pid=os.getpid(),
        )
        with make_executor(executor_kind, workers, address) as executor:
            for name in selected:
                waits_for = _failed_input(name, summary)
                if waits_for is not None:  # its input is incomplete: publish nothing from it
                    summary.skipped[name] = waits_for
                    runlog.event("stage_skipped", stage=name, reads=waits_for)
                    log.warning("%s not run: it reads %s, which had failed tasks", name, waits_for)
                    continue
                stage = get_stage(name)
                context = StageContext(
                    workdir=workdir,
                    config=config,
                    executor=ObservedExecutor(executor, runlog, name),
                    show_progress=show_progress,
                    releases_dir=releases_dir,
                    data_cards_dir=data_cards_dir,
                    chunk_size=chunk_size,
                    options=dict(options or {}),
                )
                start = time.perf_counter()
                runlog.event("stage_start", stage=name)
                try:
                    with _spinner(name, show_progress and stage.spinner):
                        summary.results[name] = stage.run(context)
                except Exception as error:
                    runlog.event("error", stage=name, error=describe_exception(error))
                    with contextlib.suppress(AttributeError):  # what ran before it, to show
                        error.partial_summary = summary  # type: ignore[attr-defined]
                    raise
                except KeyboardInterrupt as error:  # SIGINT, or SIGTERM (runs.signals)
                    error.stage = name  # type: ignore[attr-defined]  # for the user's message
                    signame = signal.Signals(signal_of(error)).name
                    runlog.event("interrupted", stage=name, signal=signame)
                    raise
                summary.stage_seconds[name] = time.perf_counter() - start
                line = stage_line(name, summary)
                runlog.event("stage_end", stage=name, **line.log_fields())
                if line.failed:
                    summary.failed[name] = line.failed
        runlog.event("run_end", seconds=round(sum(summary.stage_seconds.values()), 3))
    for name, seconds in summary.stage_seconds.items():
        log.info("stage %s took %.1f s", name, seconds)
    return summary


def _failed_input(stage: str, summary: PipelineSummary) -> str | None:
    """A stage ``stage`` reads that had failed tasks or was held back itself, or None.

    A stage that read incomplete input would carry the gap on: a release would publish
    without the objects whose trials failed, for good (releases are immutable).
    """
    for read in STAGE_READS.get(stage, ()):
        if read in summary.failed or read in summary.skipped:
            return read
    return None


@contextlib.contextmanager
def _spinner(stage: str, enabled: bool) -> Iterator[None]:
    """A spinner for the stages without a per-object bar (filter, split, release)."""
    if not enabled:
        yield
        return
    with console.status(styled(stage, "bold", " …")):
        yield
