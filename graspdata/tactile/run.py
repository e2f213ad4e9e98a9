"""The visual-tactile stage end to end: choose objects, run every trial, publish the release.

``graspdata run`` (stage ``tactile``) and ``graspdata tactile run`` both call
``run_tactile_stage``; the trials are cached per (object, weight level) in the workdir,
so a rerun only publishes (or finds the identical release already published).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from graspdata.config import PipelineConfig, TactileStageConfig
from graspdata.executors import Executor
from graspdata.hand_folders import HandFolderError
from graspdata.hands import get_hand, require_hand
from graspdata.release.layout import unpublished_detail
from graspdata.release.publish import publication_state
from graspdata.stage import (
    Stage,
    StageContext,
    StageInputError,
    StageLine,
    StageStatus,
    StatusContext,
    combine_counts,
)
from graspdata.tactile.conditions import FillModel
from graspdata.tactile.publish import (
    TactileReleaseSettings,
    TactileReleaseSummary,
    publish_tactile_release,
)
from graspdata.tactile.stage import (
    TactileJob,
    TactileStageSummary,
    job_cache_key,
    plan_jobs,
    run_jobs,
    select_objects,
)
from graspdata.tactile.taxels import require_taxel_layout
from graspdata.workdir import read_cache_key

log = logging.getLogger(__name__)


@dataclass
class TactileRunSummary:
    """The trials simulated and the release published."""

    trials: TactileStageSummary
    release: TactileReleaseSummary | None

    def published_paths(self) -> list[Path]:
        """The release folder, when the trials were published."""
        return [self.release.path] if self.release is not None else []


def tactile_settings(config: PipelineConfig) -> TactileStageConfig:
    """The ``[tactile]`` section (ValueError when the config has none)."""
    if config.tactile is None:
        raise ValueError(f"pipeline {config.pipeline.name!r} has no [tactile] section")
    return config.tactile


def tactile_jobs(workdir: Path, config: PipelineConfig) -> list[TactileJob]:
    """The stage's jobs for ``config`` on ``workdir`` (objects from its object table), each
    with the driver's hand model, which its worker's must be."""
    section = tactile_settings(config)
    objects = select_objects(workdir, section.object_ids, section.families, section.max_objects)
    return plan_jobs(
        workdir,
        objects,
        dict(section.weight_levels),
        list(section.force_levels_ma),
        list(section.directions),
        section.trials_per_condition,
        section.seed if section.seed is not None else config.pipeline.seed,
        section.hand,
        section.tactile_protocol(),
        section.sim_params(),
        _fill_model(section),
        get_hand(section.hand).model_sha256,
    )


def _fill_model(section: TactileStageConfig) -> FillModel:
    return FillModel(
        section.fill_density_kg_m3, section.fill_volume_fraction, section.empty_mass_kg
    )


def release_settings(config: PipelineConfig) -> TactileReleaseSettings:
    """What the release records besides the trials, from the config."""
    section = tactile_settings(config)
    return TactileReleaseSettings(
        name=section.name or f"{config.pipeline.name}-tactile",
        version=section.version,
        license=section.license,
        seed=section.seed if section.seed is not None else config.pipeline.seed,
        test_fraction=section.test_fraction,
        hand=get_hand(section.hand),
        protocol=section.tactile_protocol(),
        params=section.sim_params(),
        fill_model=_fill_model(section),
        weight_levels=dict(section.weight_levels),
        force_levels_ma=list(section.force_levels_ma),
        directions=list(section.directions),
        trials_per_condition=section.trials_per_condition,
        pipeline_config=config.resolved_for("tactile"),
    )


def run_tactile_stage(
    workdir: Path,
    config: PipelineConfig,
    releases_dir: Path,
    data_cards_dir: Path | None,
    executor: Executor | None = None,
    show_progress: bool = False,
    publish: bool = True,
) -> TactileRunSummary:
    """Simulate every trial (cached) and, with ``publish``, publish the release."""
    require_taxel_layout(get_hand(tactile_settings(config).hand))
    jobs = tactile_jobs(workdir, config)
    trials = run_jobs(jobs, executor, show_progress)
    for name, error in trials.failures.items():
        log.warning("tactile trials failed for %s: %s", name, error)
    if trials.failures or not publish:
        return TactileRunSummary(trials, None)
    unstable = sum(o.n_unstable for o in trials.outcomes)
    release = publish_tactile_release(
        workdir, jobs, release_settings(config), releases_dir, data_cards_dir, unstable
    )
    return TactileRunSummary(trials, release)


def _run(ctx: StageContext) -> TactileRunSummary:
    """Seed 002's visual-tactile trials and their release, as ``graspdata run`` runs them."""
    result = run_tactile_stage(
        ctx.workdir,
        ctx.config,
        ctx.releases_dir,
        ctx.data_cards_dir,
        ctx.executor,
        ctx.show_progress,
        publish=bool(ctx.options.get("publish", True)),
    )
    trials = result.trials  # failed jobs are the stage line's: the runner reports them
    log.info(
        "tactile: %d trials, %d successful on %d jobs; release %s",
        trials.n_trials,
        trials.n_success,
        len(trials.outcomes),
        result.release.path if result.release else "not published",
    )
    return result


def _line(result: TactileRunSummary, seconds: float) -> StageLine:
    trials, release = result.trials, result.release
    fresh = [o for o in trials.outcomes if not o.cache_hit]
    state = "not published"
    if release is not None:
        state = f"{publication_state(release.already_published)}: {release.path}"
    return StageLine(
        "tactile",
        seconds,
        f"{trials.n_trials} trials",
        len(trials.outcomes) - len(fresh),
        len(trials.failures),
        f"success {trials.n_success}/{trials.n_trials}; {state}",
        facts={"failures": dict(trials.failures), "n_success": trials.n_success},
    )


def _status(ctx: StatusContext) -> StageStatus:
    """Per (object, weight level) job: its shard's cache key against the expected one."""
    try:
        jobs = tactile_jobs(ctx.workdir, ctx.config)
    except HandFolderError:  # the hand's folder, not the objects: said as it is
        raise
    except ValueError as error:  # no object table yet (a first run in its object stage)
        return StageStatus("tactile", "pending", pending=1, detail=f"waits for objects: {error}")
    failed_names = ctx.run.failed.get("tactile", {})  # the run log names a job's object
    done = pending = stale = failed = 0
    for job in jobs:
        if job.arrays_path.is_file() and (
            read_cache_key(job.table_path)
            == job_cache_key(job, get_hand(job.hand_name).model_sha256)
        ):
            done += 1
        elif job.name in failed_names or job.object_id in failed_names:
            failed += 1
        elif job.table_path.is_file():
            stale += 1
        else:
            pending += 1
    state = combine_counts(done, pending, stale, failed)
    detail = f"jobs {done}/{len(jobs)}"
    if state == "done":
        section = tactile_settings(ctx.config)
        name = section.name or f"{ctx.config.pipeline.name}-tactile"
        unpublished = unpublished_detail(ctx.releases_dir, name, section.version)
        if unpublished:  # simulated, but the release was refused or never made: no job is
            # final until it is published (the held-back rule of graspdata.runs.status)
            return StageStatus(
                "tactile", "pending", pending=done, detail=f"{detail}; {unpublished}"
            )
    return StageStatus("tactile", state, done, pending, stale, failed, detail)


def _preflight(config: PipelineConfig) -> None:
    """The configured hand loads and has the touch sensors' layout."""
    hand = require_hand(tactile_settings(config).hand, "tactile")
    try:
        require_taxel_layout(hand)
    except ValueError as error:
        raise StageInputError(str(error)) from None


STAGE = Stage("tactile", _run, _line, _status, preflight=_preflight)
