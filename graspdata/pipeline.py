"""Run the stages a pipeline config lists, in order, on one workdir.

This module sits above every stage: it is the only place that knows the
sequence. Stages never import each other's runners.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from graspdata import __version__
from graspdata.atomic import sha256_json, write_json_atomic
from graspdata.config import CornellStageConfig, PipelineConfig
from graspdata.console import console, styled
from graspdata.executors import Executor, describe_exception, make_executor
from graspdata.hands import DEFAULT_HAND
from graspdata.objects.stage import ObjectStageSummary, build_objects
from graspdata.release.layout import DEFAULT_DATA_CARDS_DIR, DEFAULT_RELEASES_DIR
from graspdata.runs.lock import workdir_lock
from graspdata.runs.log import ObservedExecutor, RunLog
from graspdata.runs.summary import stage_line

if TYPE_CHECKING:  # the Cornell stage imports MuJoCo and trimesh; only load it when run
    from graspdata.cornell.stage import CornellStageSummary
    from graspdata.release.filter import FilterResult
    from graspdata.release.stage import SplitSummary
    from graspdata.release.writer import ReleaseSummary
    from graspdata.sampling.stage import SampleStageSummary
    from graspdata.sim.stage import SimulateStageSummary
    from graspdata.tactile.run import TactileRunSummary

log = logging.getLogger(__name__)


@dataclass
class PipelineSummary:
    """Per-stage seconds and the counts a user wants at the end of a run."""

    stage_seconds: dict[str, float] = field(default_factory=dict)
    objects: ObjectStageSummary | None = None
    sample: SampleStageSummary | None = None
    simulate: SimulateStageSummary | None = None
    cornell: CornellStageSummary | None = None
    filter: FilterResult | None = None
    split: SplitSummary | None = None
    release: ReleaseSummary | None = None
    tactile: TactileRunSummary | None = None

    @property
    def rejected(self) -> int:
        return self.objects.rejected if self.objects else 0

    def published_paths(self) -> list[Path]:
        """The release folders this run published (or found already published)."""
        paths = [self.release.path] if self.release is not None else []
        if self.tactile is not None and self.tactile.release is not None:
            paths.append(self.tactile.release.path)
        return paths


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
) -> PipelineSummary:
    """Run every listed stage; the resolved config is saved in the workdir.

    The release stage publishes into ``releases_dir`` (default: the config's ``[release]
    dir``, else ``./releases``) and copies its data card into ``data_cards_dir`` (both
    relative to the current folder unless absolute). Every run
    holds the workdir's lock and writes ``WORKDIR/logs/run-<n>.jsonl``; ``executor_kind``
    ``ray`` (with ``address``) runs the per-object tasks on Ray, ``chunk_size`` is the
    candidates per simulation task (default: per object, ``graspdata.sim.chunks``).
    Neither changes a byte of the outputs.
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    releases_dir = releases_folder(config, releases_dir)
    summary = PipelineSummary()
    with workdir_lock(workdir), RunLog.create(workdir) as runlog:
        write_json_atomic(workdir / "pipeline.resolved.json", config.resolved())
        runlog.event(
            "run_start",
            pipeline=config.pipeline.name,
            stages=list(config.pipeline.stages),
            config_sha256=sha256_json(config.resolved()),
            executor=executor_kind,
            address=address,
            workers=workers,
            chunk_size=chunk_size,
            graspdata_version=__version__,
            pid=os.getpid(),
        )
        with make_executor(executor_kind, workers, address) as executor:
            for stage in config.pipeline.stages:
                start = time.perf_counter()
                runlog.event("stage_start", stage=stage)
                observed = ObservedExecutor(executor, runlog, stage)
                try:
                    _run_stage(
                        stage,
                        config,
                        workdir,
                        summary,
                        observed,
                        show_progress,
                        releases_dir,
                        data_cards_dir,
                        chunk_size,
                    )
                except Exception as error:
                    runlog.event("error", stage=stage, error=describe_exception(error))
                    raise
                summary.stage_seconds[stage] = time.perf_counter() - start
                runlog.event("stage_end", stage=stage, **stage_line(stage, summary).log_fields())
        runlog.event("run_end", seconds=round(sum(summary.stage_seconds.values()), 3))
    for stage, seconds in summary.stage_seconds.items():
        log.info("stage %s took %.1f s", stage, seconds)
    return summary


def releases_folder(config: PipelineConfig, given: Path | None = None) -> Path:
    """Where releases go: ``given`` (``--releases``), the config's ``[release] dir``, or
    ``./releases`` of the current folder."""
    if given is not None:
        return Path(given)
    if config.release is not None and config.release.dir is not None:
        return config.release.dir
    return DEFAULT_RELEASES_DIR


def _run_stage(
    stage: str,
    config: PipelineConfig,
    workdir: Path,
    summary: PipelineSummary,
    executor: Executor,
    show_progress: bool,
    releases_dir: Path,
    data_cards_dir: Path | None,
    chunk_size: int | None,
) -> None:
    """Run one stage and store its result in ``summary``."""
    if stage == "objects" and config.objects is not None:
        summary.objects = build_objects(
            workdir,
            config.objects,
            seed=config.pipeline.seed,
            executor=executor,
            show_progress=show_progress,
        )
        counts = summary.objects.status_counts
        log.info(
            "objects: %d ok, %d repaired, %d rejected (%d cached) -> %s",
            counts["ok"],
            counts["repaired"],
            counts["rejected"],
            summary.objects.cache_hits,
            summary.objects.table,
        )
    if stage == "sample" and config.sample is not None:
        summary.sample = _run_sample(config, workdir, executor, show_progress)
    if stage == "simulate" and config.simulate is not None:
        summary.simulate = _run_simulate(config, workdir, executor, show_progress, chunk_size)
    if stage == "cornell" and config.cornell is not None:
        summary.cornell = _run_cornell(config.cornell, config.pipeline.seed, workdir, show_progress)
    if stage == "tactile" and config.tactile is not None:
        summary.tactile = _run_tactile(
            config, workdir, executor, show_progress, releases_dir, data_cards_dir
        )
    if stage in ("filter", "split", "release"):
        with _spinner(stage, show_progress):
            _run_dataset_stage(stage, config, workdir, summary, releases_dir, data_cards_dir)


def _run_sample(
    config: PipelineConfig, workdir: Path, executor: Executor, show_progress: bool
) -> SampleStageSummary:
    from graspdata.sampling.stage import build_candidates

    assert config.sample is not None
    result = build_candidates(
        workdir, config.sample, config.pipeline.seed, executor, show_progress=show_progress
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


def _run_simulate(
    config: PipelineConfig,
    workdir: Path,
    executor: Executor,
    show_progress: bool,
    chunk_size: int | None = None,
) -> SimulateStageSummary:
    from graspdata.sim.stage import build_trials, format_success_by_family, success_by_family

    assert config.simulate is not None
    hand = config.sample.hand if config.sample is not None else DEFAULT_HAND
    result = build_trials(
        workdir,
        config.simulate.sim_params(),
        hand,
        executor,
        penetration=config.simulate.penetration,
        show_progress=show_progress,
        chunk_size=chunk_size,
    )
    rate = result.n_success / result.n_trials if result.n_trials else 0.0
    log.info(
        "simulate: %d trials, %d successful (%.1f %%) on %d objects in %.1f s",
        result.n_trials,
        result.n_success,
        100 * rate,
        len(result.outcomes),
        result.seconds,
    )
    log.info(
        "simulate: success by family: %s", format_success_by_family(success_by_family(workdir))
    )
    if config.simulate.audit_trials:
        from graspdata.sim.audit import format_audit
        from graspdata.sim.stage import run_label_audit

        audit = run_label_audit(
            workdir,
            config.simulate.sim_params(),
            hand,
            config.simulate.audit_trials,
            config.pipeline.seed,
        )
        log.info("simulate: %s", format_audit(audit))
    for object_id, error in result.failures.items():
        log.warning("simulate failed for %s: %s", object_id, error)
    return result


def _run_cornell(
    stage_config: CornellStageConfig, seed: int, workdir: Path, show_progress: bool
) -> CornellStageSummary:
    from graspdata.cornell.stage import cornell_benchmarks_dir, run_cornell_stage

    result = run_cornell_stage(workdir, stage_config, seed, show_progress)
    synthesis = result.synthesis
    log.info(
        "cornell: %d images (%s) -> %s; benchmarks %s -> %s",
        synthesis.images_written,
        "reused" if synthesis.reused else f"{synthesis.images_per_second:.2f} images/s",
        synthesis.out_dir,
        ", ".join(result.benchmarks),
        cornell_benchmarks_dir(workdir),
    )
    return result


def _run_tactile(
    config: PipelineConfig,
    workdir: Path,
    executor: Executor,
    show_progress: bool,
    releases_dir: Path,
    data_cards_dir: Path | None,
) -> TactileRunSummary:
    """Seed 002's visual-tactile trials and their release (graspdata.tactile)."""
    from graspdata.tactile.run import run_tactile_stage

    result = run_tactile_stage(
        workdir, config, releases_dir, data_cards_dir, executor, show_progress
    )
    trials = result.trials
    if trials.failures:
        name, error = next(iter(trials.failures.items()))
        raise RuntimeError(f"tactile: {len(trials.failures)} job(s) failed, e.g. {name}: {error}")
    log.info(
        "tactile: %d trials, %d successful on %d jobs; release %s",
        trials.n_trials,
        trials.n_success,
        len(trials.outcomes),
        result.release.path if result.release else "not published",
    )
    return result


def _run_dataset_stage(
    stage: str,
    config: PipelineConfig,
    workdir: Path,
    summary: PipelineSummary,
    releases_dir: Path,
    data_cards_dir: Path | None,
) -> None:
    """The filter, split and release stages (graspdata.release.stage)."""
    from graspdata.release import stage as dataset

    if stage == "filter":
        summary.filter = dataset.run_filter_stage(workdir, config)
        for line in summary.filter.report_lines():
            log.info("filter: %s", line)
    elif stage == "split":
        summary.split = dataset.run_split_stage(workdir, config)
        log.info("split: %s -> %s", summary.split.per_split, summary.split.table)
    else:
        summary.release = dataset.run_release_stage(workdir, config, releases_dir, data_cards_dir)
        log.info(
            "release: %s %s (content sha256 %s)",
            "already published, identical:" if summary.release.already_published else "published",
            summary.release.path,
            summary.release.content_sha256,
        )


@contextlib.contextmanager
def _spinner(stage: str, enabled: bool) -> Iterator[None]:
    """A spinner for the stages without a per-object bar (filter, split, release)."""
    if not enabled:
        yield
        return
    with console.status(styled(stage, "bold", " …")):
        yield
