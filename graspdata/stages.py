"""The registry: every stage of graspdata, one line each, in pipeline order.

A line names the stage, the stages whose workdir output it reads, and the module whose
``Stage`` object runs it. Everything that lists stages is derived from here: the
config's ``StageName`` and order check, ``graspdata run``, the single-stage commands,
``graspdata status`` and the end-of-run table. Adding a stage is one module plus one
line. This module imports nothing: ``graspdata.stage.get_stage`` imports a stage's module
only when the stage is used (most import MuJoCo).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StageEntry:
    """A registry line: the stage's name, what it reads, where its ``Stage`` lives."""

    name: str
    reads: tuple[str, ...]
    module: str
    attribute: str = "STAGE"


REGISTRY: tuple[StageEntry, ...] = (
    StageEntry("objects", (), "graspdata.objects.stage"),
    StageEntry("sample", ("objects",), "graspdata.sampling.stage"),
    StageEntry("simulate", ("objects", "sample"), "graspdata.sim.stage"),
    StageEntry("filter", ("objects", "simulate"), "graspdata.release.stage", "FILTER"),
    StageEntry("split", ("objects", "simulate", "filter"), "graspdata.release.stage", "SPLIT"),
    StageEntry(
        "release", ("objects", "simulate", "filter", "split"), "graspdata.release.stage", "RELEASE"
    ),
    StageEntry("cornell", ("objects",), "graspdata.cornell.stage"),
    StageEntry("tactile", ("objects",), "graspdata.tactile.run"),
    # reads its [evaluate] predictions and objects source, not this workdir's stages
    StageEntry("evaluate", (), "graspdata.evaluation.stage"),
)

STAGE_NAMES: tuple[str, ...] = tuple(entry.name for entry in REGISTRY)
# The stages whose workdir output each stage reads. A listed stage must come after every
# listed stage it reads; one that is not listed is taken from the workdir as it is (a
# release-only pipeline over a simulated workdir).
STAGE_READS: dict[str, tuple[str, ...]] = {entry.name: entry.reads for entry in REGISTRY}


def upstream_stages(stage: str) -> tuple[str, ...]:
    """``stage`` and every stage whose output it reads, directly or not, in pipeline order."""
    needed = {stage}
    pending = [stage]
    while pending:
        for read in STAGE_READS.get(pending.pop(), ()):
            if read not in needed:
                needed.add(read)
                pending.append(read)
    return tuple(name for name in STAGE_NAMES if name in needed)


def stage_order_problem(stages: list[str]) -> str | None:
    """Why ``stages`` cannot run in this order (a stage before one it reads), or None."""
    for stage in stages:
        if stages.count(stage) > 1:
            return f"{stage!r} is listed twice"
    for position, stage in enumerate(stages):
        later = [s for s in STAGE_READS.get(stage, ()) if s in stages[position + 1 :]]
        if later:
            return f"{stage!r} reads the output of {later[0]!r}, which is listed after it"
    return None
