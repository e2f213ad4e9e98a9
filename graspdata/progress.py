"""Rich progress bars for long stages, silent under ``--quiet`` or without a terminal."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from graspdata.console import console


class RateColumn(ProgressColumn):
    """Items per second over the bar's recent window (rich's own speed estimate)."""

    def __init__(self, unit: str) -> None:
        super().__init__()
        self.unit = unit

    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        return Text("" if speed is None else f"{speed:,.1f} {self.unit}/s")


@contextlib.contextmanager
def progress_bar(
    description: str, total: int, enabled: bool = True, unit: str | None = None
) -> Iterator[Callable[..., None]]:
    """Yield an ``advance(steps=1)`` callable that moves a bar of ``total`` steps.

    With ``unit`` (``"trials"``) the bar also shows the rate, so a long stage's
    throughput can be read off while it runs.
    """
    if not enabled:
        yield lambda steps=1: None
        return
    columns = [
        TextColumn("{task.description}", style="bold", markup=False),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    ]
    if unit is not None:
        columns.append(RateColumn(unit))
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(description, total=total)
        yield lambda steps=1: progress.advance(task, steps)
