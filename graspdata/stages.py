"""The registry: every stage of graspdata, one line each, in pipeline order.

A line names the stage, the stages whose workdir output it reads, and the module whose
``Stage`` object runs it. Everything that lists stages is derived from here: the
config's ``StageName`` and order check, ``graspdata run``, the single-stage commands,
``graspdata status`` and the end-of-run table. Adding a stage is one module plus one
line. Stage modules are imported only when a stage is used (most import MuJoCo).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from graspdata.stage import Stage


@dataclass(frozen=True)
class StageEntry:
    """A registry line: the stage's name, what it reads, where its ``Stage`` lives."""

    name: str
    reads: tuple[str, ...]
    module: str
    attribute: str = "STAGE"

    def load(self) -> Stage:
        """The ``Stage`` object (imports its module)."""
        stage = getattr(importlib.import_module(self.module), self.attribute)
        assert stage.name == self.name, f"{self.module}.{self.attribute} is {stage.name!r}"
        return stage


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
)

STAGE_NAMES: tuple[str, ...] = tuple(entry.name for entry in REGISTRY)
# The stages whose workdir output each stage reads. A listed stage must come after every
# listed stage it reads; one that is not listed is taken from the workdir as it is (a
# release-only pipeline over a simulated workdir).
STAGE_READS: dict[str, tuple[str, ...]] = {entry.name: entry.reads for entry in REGISTRY}


def get_stage(name: str) -> Stage:
    """The ``Stage`` called ``name``; KeyError for an unknown name."""
    for entry in REGISTRY:
        if entry.name == name:
            return entry.load()
    raise KeyError(f"unknown stage {name!r}; stages: {', '.join(STAGE_NAMES)}")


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
