"""The end-of-run summary: per stage its time, work done, cache hits, failures and yield.

The same facts go into the run log's ``stage_end`` events and into the table that
``graspdata run`` prints, so what a user reads on the terminal is what the log keeps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.table import Table

from graspdata.stage import StageLine, get_stage
from graspdata.stages import STAGE_NAMES

__all__ = ["PipelineSummary", "StageLine", "stage_line", "summary_tables"]


@dataclass
class PipelineSummary:
    """Per-stage seconds and results; ``summary.<stage>`` is that stage's result or None."""

    stage_seconds: dict[str, float] = field(default_factory=dict)
    results: dict[str, Any] = field(default_factory=dict)
    # Stages with failed tasks (stage -> how many), and the stages not run because they
    # read the output of one of those (stage -> the stage it waits for).
    failed: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    def __getattr__(self, name: str) -> Any:
        results = self.__dict__.get("results", {})
        if name in results or name in STAGE_NAMES:
            return results.get(name)
        raise AttributeError(name)

    @property
    def rejected(self) -> int:
        objects = self.results.get("objects")
        return objects.rejected if objects is not None else 0

    def incomplete_message(self) -> str | None:
        """One line on failed tasks and the stages they held back; None if all ran."""
        if not self.failed:
            return None
        failed = ", ".join(
            f"{stage} ({n} failed task{'s' * (n != 1)})" for stage, n in self.failed.items()
        )
        skipped = ", ".join(self.skipped)
        held = f"; not run, since they read its output: {skipped}" if skipped else ""
        return (
            f"incomplete: {failed}{held}. Fix what the warnings above name and rerun: "
            "finished work is reused"
        )

    def published_paths(self) -> list[Path]:
        """The release folders this run published (or found already published): every
        stage result that has ``published_paths()`` names its own."""
        return [
            Path(path)
            for result in self.results.values()
            if hasattr(result, "published_paths")
            for path in result.published_paths()
        ]


def stage_line(stage: str, summary: PipelineSummary) -> StageLine:
    """The summary line of ``stage`` from what the run recorded for it."""
    seconds = summary.stage_seconds.get(stage, 0.0)
    result = summary.results.get(stage)
    if result is None:
        return StageLine(stage, seconds, "done")
    return get_stage(stage).line(result, seconds)


def rejected_objects(summary: PipelineSummary) -> list[tuple[str, str]]:
    """``(object_id, reason)`` of every object the object stage rejected."""
    objects = summary.results.get("objects")
    if objects is None:
        return []
    return [
        (r["object_id"], r["error"] or "") for r in objects.records if r["status"] == "rejected"
    ]


def _pipeline_position(stage: str) -> int:
    """Where ``stage`` stands in the registry (unregistered names last)."""
    return STAGE_NAMES.index(stage) if stage in STAGE_NAMES else len(STAGE_NAMES)


def summary_tables(summary: PipelineSummary) -> list[Table]:
    """The stage table, and a table of rejected objects when there are any."""
    stages = Table(title="graspdata run", title_justify="left")
    for column in ("stage", "seconds", "done", "cached", "failed", "detail"):
        stages.add_column(column, justify="right" if column in ("seconds", "cached") else "left")
    ran = [*summary.stage_seconds, *summary.skipped]
    for stage in sorted(ran, key=_pipeline_position):  # a held-back stage in its place
        if stage in summary.skipped:
            reads = summary.skipped[stage]
            stages.add_row(stage, "", "not run", "", "", f"reads {reads}, which had failed tasks")
            continue
        line = stage_line(stage, summary)
        cached = "" if line.cached is None else str(line.cached)
        stages.add_row(
            stage, f"{line.seconds:.1f}", line.done, cached, str(line.failed), line.detail
        )
    stages.add_row("total", f"{sum(summary.stage_seconds.values()):.1f}", "", "", "", "")
    tables = [stages]
    rejected = rejected_objects(summary)
    if rejected:
        table = Table(title="rejected objects", title_justify="left")
        table.add_column("object_id")
        table.add_column("reason")
        for object_id, reason in rejected:
            table.add_row(object_id, reason)
        tables.append(table)
    return tables
