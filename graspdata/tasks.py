"""The one per-item task loop every stage uses: map on an executor, show progress, collect.

Stages describe their tasks (a picklable module-level function and its jobs) and get
back each job's value or its one-line error; they never call ``map_unordered`` or draw
a progress bar themselves. A task's failure never stops the others.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Generic, TypeVar

from graspdata.executors import Executor, InlineExecutor, TaskResult
from graspdata.progress import progress_bar

T = TypeVar("T")
R = TypeVar("R")


@dataclass
class TaskResults(Generic[R]):
    """Per job index: its value, or the error that stopped it."""

    values: dict[int, R] = field(default_factory=dict)
    errors: dict[int, str] = field(default_factory=dict)

    def in_order(self) -> list[R]:
        """The values of the jobs that succeeded, in job order."""
        return [self.values[i] for i in sorted(self.values)]


def run_tasks(
    fn: Callable[[T], R],
    jobs: Sequence[T],
    executor: Executor | None = None,
    label: str = "tasks",
    show_progress: bool = False,
    *,
    weight: Callable[[T], int] | None = None,
    unit: str | None = None,
    already_done: int = 0,
    on_result: Callable[[TaskResult[R]], None] | None = None,
) -> TaskResults[R]:
    """Run ``fn`` on every job (inline without an executor) under one progress bar.

    ``weight`` counts a job's steps on the bar (trials of a chunk; default 1), and
    ``already_done`` steps were done before (cache hits). ``on_result`` sees every
    result as it completes (a stage merging an object once its last chunk is in).
    """
    executor = executor or InlineExecutor()
    steps = weight or (lambda _job: 1)
    total = already_done + sum(steps(job) for job in jobs)
    results: TaskResults[R] = TaskResults()
    with progress_bar(label, total, enabled=show_progress, unit=unit) as advance:
        if already_done:
            advance(already_done)
        for result in executor.map_unordered(fn, jobs):
            if result.ok and result.value is not None:
                results.values[result.index] = result.value
            else:
                results.errors[result.index] = result.error or "unknown error"
            if on_result is not None:
                on_result(result)
            advance(steps(jobs[result.index]))
    return results
