"""The stage interface: what every stage declares, and what the runner hands it.

A stage is one module that defines a ``Stage``: how to run it on a ``StageContext``
(the workdir, the config, an executor the runner owns, where releases go), the summary
line of its result, and its status read from the workdir's files. Its name and the
stages it reads are one line of the registry (``graspdata.stages``), so that the
pipeline order and the config can be checked without importing any stage.

This module imports no stage and nothing heavy: every floor may use it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from graspdata import stages

if TYPE_CHECKING:
    from graspdata.config import PipelineConfig
    from graspdata.executors import Executor


class StageInputError(ValueError):
    """A stage's input, not the code, is wrong: a bad file, or a config the data cannot meet.

    Its message names what and where. The commands print it as one line and exit 2,
    ``graspdata run`` included, rather than a traceback; nothing published is touched.
    """


@dataclass(frozen=True)
class StageContext:
    """Everything a stage may use; the runner builds it (stages never make executors)."""

    workdir: Path
    config: PipelineConfig
    executor: Executor
    show_progress: bool = True
    releases_dir: Path = Path("releases")
    data_cards_dir: Path | None = Path("data_cards")
    chunk_size: int | None = None
    # What a single-stage command asks beyond the config (objects: merge into the table;
    # release: force_version; tactile: publish). ``graspdata run`` passes none.
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class StageLine:
    """One stage of a finished run, as the summary shows it."""

    stage: str
    seconds: float
    done: str
    cached: int | None = None
    failed: int = 0
    detail: str = ""
    facts: dict[str, Any] = field(default_factory=dict)  # machine-readable extras

    def __post_init__(self) -> None:
        # the runner holds back the stages after one with failed tasks: a count, never text
        if not isinstance(self.failed, int) or isinstance(self.failed, bool) or self.failed < 0:
            raise TypeError(
                f"StageLine({self.stage!r}).failed must be a count, not {self.failed!r}"
            )

    def log_fields(self) -> dict[str, Any]:
        """The fields of the ``stage_end`` event."""
        return {
            "seconds": round(self.seconds, 3),
            "done": self.done,
            "cached": self.cached,
            "failed": self.failed,
            "detail": self.detail,
            **self.facts,
        }


@dataclass(frozen=True)
class StageStatus:
    """One stage of a workdir: ``state`` is done, partial, pending, stale or failed.

    The counts are its items (objects, or 1 for a whole table or release) by what a rerun
    would do with them. A stage held back by a stage it reads, or by a run stopped in it,
    is pending with no item done: none is final until that is resolved.
    """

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
    stages_started: frozenset[str] = frozenset()
    releases_dir: Path | None = None  # where that run published (its --releases)
    # stages whose newest run stopped in them (an error, a refused publish, an interrupt)
    stages_unfinished: frozenset[str] = frozenset()

    def interrupted_in(self, stage: str) -> bool:
        """Whether the last run started ``stage`` and stopped before it ended."""
        return stage in self.stages_started and stage not in self.stages_ended


@dataclass(frozen=True)
class StatusContext:
    """What a stage's status reads: the workdir, the last run's config and log."""

    workdir: Path
    config: PipelineConfig
    run: LastRun
    releases_dir: Path = Path("releases")


@dataclass(frozen=True)
class Stage:
    """A stage: how it runs, how its result is summarised, how its status is read."""

    name: str
    run: Callable[[StageContext], Any]
    line: Callable[[Any, float], StageLine]
    status: Callable[[StatusContext], StageStatus]
    spinner: bool = False  # no per-task bar of its own: the runner shows a spinner
    # Cheap checks of what the stage needs besides earlier stages' outputs (a hand folder),
    # run by the runner before any stage starts; it raises a ``StageInputError``.
    preflight: Callable[[PipelineConfig], None] | None = None


def combine_counts(done: int, pending: int, stale: int, failed: int) -> str:
    """A per-object stage's state from its counts."""
    if failed and not pending and not stale:
        return "failed"
    if pending or stale:
        return "partial" if done else ("stale" if stale and not pending else "pending")
    return "done"


def percent(part: int, whole: int) -> str:
    """``12.5 %``, or ``n/a`` of nothing."""
    return f"{100 * part / whole:.1f} %" if whole else "n/a"


def parquet_rows(path: Path) -> int:
    """Rows of a Parquet file, from its footer."""
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.num_rows


def get_stage(name: str) -> Stage:
    """The ``Stage`` called ``name`` from the registry (imports its module only now)."""
    for entry in stages.REGISTRY:  # read at call time: a test may add a line
        if entry.name == name:
            stage = getattr(importlib.import_module(entry.module), entry.attribute)
            assert stage.name == name, f"{entry.module}.{entry.attribute} is {stage.name!r}"
            return stage
    known = ", ".join(entry.name for entry in stages.REGISTRY)
    raise KeyError(f"unknown stage {name!r}; stages: {known}")
