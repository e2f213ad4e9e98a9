"""The pipeline's Cornell stage: synthesize Cornell-format data, build the CL benchmarks.

``WORKDIR/cornell/data`` receives the synthesized dataset (real Cornell layout, see
:mod:`graspdata.cornell.synth`); it is reused as it is when its manifest's synthesis
key matches (same objects, image count, seed and settings), so a pipeline rerun only
rebuilds the cheap benchmarks. ``WORKDIR/cornell/benchmarks/<name>`` receives each
configured benchmark (:mod:`graspdata.cornell.benchmarks`), and the benchmarks are
published as the release ``RELEASES/<name>/<version>`` (:mod:`graspdata.cornell.release`)
through the path every release kind shares.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

from graspdata.config import CornellStageConfig, PipelineConfig
from graspdata.cornell.benchmarks import (
    Benchmark,
    build_benchmark,
    collect_images,
    load_shape_map,
    write_benchmark,
)
from graspdata.cornell.reader import open_cornell
from graspdata.cornell.release import SOURCE_LABEL, build_cornell_release
from graspdata.cornell.synth import SynthesisSummary, synthesize
from graspdata.release.layout import release_dir, unpublished_detail
from graspdata.release.publish import PublishedRelease, publication_state, publish_release
from graspdata.stage import Stage, StageContext, StageLine, StageStatus, StatusContext

log = logging.getLogger(__name__)


@dataclass
class CornellStageSummary:
    """What the stage produced: the synthesis, each benchmark's folder, and warnings."""

    synthesis: SynthesisSummary
    benchmarks: dict[str, Path] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    release: PublishedRelease | None = None

    def published_paths(self) -> list[Path]:
        """The release folder, when the benchmarks were published."""
        return [self.release.path] if self.release is not None else []


def cornell_data_dir(workdir: Path) -> Path:
    """The synthesized Cornell dataset inside a workdir."""
    return Path(workdir) / "cornell" / "data"


def cornell_benchmarks_dir(workdir: Path) -> Path:
    """The benchmark folders inside a workdir."""
    return Path(workdir) / "cornell" / "benchmarks"


def run_cornell_stage(
    workdir: Path, config: CornellStageConfig, seed: int, show_progress: bool = False
) -> CornellStageSummary:
    """Synthesize (or reuse) the data, then build and write every configured benchmark.

    ``config.seed`` (or the pipeline ``seed``) seeds both the synthesis and the splits.
    """
    stage_seed = config.seed if config.seed is not None else seed
    data = cornell_data_dir(workdir)
    synthesis = synthesize(
        workdir, data, config.images, stage_seed, reuse=True, show_progress=show_progress
    )
    summary = CornellStageSummary(synthesis)
    summary.warnings.extend(_synthesis_warnings(synthesis))
    source = open_cornell(data)
    images = collect_images(source)
    shape_map = load_shape_map() if "shape" in config.benchmarks else None
    for name in config.benchmarks:
        result = build_benchmark(name, source, stage_seed, shape_map, config.train_fraction, images)
        summary.benchmarks[name] = write_benchmark(
            result, source, cornell_benchmarks_dir(workdir), SOURCE_LABEL
        )
        summary.warnings.extend(_benchmark_warnings(result.benchmark))
    for warning in summary.warnings:
        log.warning("cornell: %s", warning)
    return summary


def _synthesis_warnings(synthesis: SynthesisSummary) -> list[str]:
    warnings = []
    if synthesis.images_written < synthesis.images_requested:
        warnings.append(
            f"{synthesis.images_requested} images requested, {synthesis.images_written} written"
        )
    if synthesis.ungraspable:
        warnings.append("no graspable pose, left out: " + ", ".join(synthesis.ungraspable))
    return warnings


def _benchmark_warnings(benchmark: Benchmark) -> list[str]:
    notes = benchmark.notes
    warnings = []
    unmapped = notes.get("unmapped_categories") or {}
    if unmapped:
        listed = ", ".join(f"{category} ({n})" for category, n in unmapped.items())
        warnings.append(f"{benchmark.name}: categories without a shape, images left out: {listed}")
    for image_id, problem in (notes.get("unreadable_files") or {}).items():
        warnings.append(f"{benchmark.name}: image {image_id} left out: {problem}")
    for key in ("empty_tasks", "fewer_objects_than_tasks"):
        if key in notes:
            warnings.append(f"{benchmark.name}: {key}: {notes[key]}")
    return warnings


def publish_cornell_release(
    summary: CornellStageSummary,
    config: PipelineConfig,
    releases_dir: Path,
    data_cards_dir: Path | None,
) -> PublishedRelease:
    """Publish the built benchmarks as ``RELEASES/<name>/<version>`` (checked, atomic)."""
    section = config.cornell
    assert section is not None
    name = section.name or f"{config.pipeline.name}-cornell"
    return publish_release(
        release_dir(releases_dir, name, section.version),
        lambda root: build_cornell_release(
            root,
            name,
            section.version,
            section.license,
            summary.benchmarks,
            summary.synthesis.manifest,
            config.resolved_for("cornell"),
        ),
        data_cards_dir,
        new_version_hint="publish under a new cornell.version",
    )


def _run(ctx: StageContext) -> CornellStageSummary:
    """The Cornell stage of ``graspdata run``: build the benchmarks, publish the release."""
    assert ctx.config.cornell is not None
    result = run_cornell_stage(
        ctx.workdir, ctx.config.cornell, ctx.config.pipeline.seed, ctx.show_progress
    )
    result.release = publish_cornell_release(
        result, ctx.config, ctx.releases_dir, ctx.data_cards_dir
    )
    synthesis = result.synthesis
    log.info(
        "cornell: %d images (%s) -> %s; benchmarks %s -> %s",
        synthesis.images_written,
        "reused" if synthesis.reused else f"{synthesis.images_per_second:.2f} images/s",
        synthesis.out_dir,
        ", ".join(result.benchmarks),
        result.release.path,
    )
    return result


def _line(result: CornellStageSummary, seconds: float) -> StageLine:
    synthesis = result.synthesis
    detail = ", ".join(result.benchmarks)
    if result.release is not None:
        detail += f"; {publication_state(result.release.already_published)}: {result.release.path}"
    return StageLine(
        "cornell",
        seconds,
        f"{synthesis.images_written} images",
        int(synthesis.reused),
        detail=detail,
    )


def _status(ctx: StatusContext) -> StageStatus:
    from graspdata.cornell.synth import (
        SynthSettings,
        read_manifest,
        synthesis_key,
        synthesis_objects,
    )

    config, workdir = ctx.config, ctx.workdir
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
    if missing:
        return StageStatus("cornell", "partial", 1, missing, detail=detail)
    name = config.cornell.name or f"{config.pipeline.name}-cornell"
    unpublished = unpublished_detail(ctx.releases_dir, name, config.cornell.version)
    if unpublished:  # built, but the release was refused or the run stopped before it
        return StageStatus("cornell", "pending", pending=1, detail=f"{detail}; {unpublished}")
    return StageStatus("cornell", "done", 1, detail=detail)


STAGE = Stage("cornell", _run, _line, _status)
