"""The structured run log ``WORKDIR/logs/run-<n>.jsonl``: one JSON object per event.

Why a file and not only the console: a run of the full-size config takes hours on a
cluster, and the questions afterwards (which object failed, why, how long did each stage
take, was it a cache hit) need an answer that survives the terminal. Every event is
written as one line and flushed at once, so a run killed with SIGKILL leaves a log whose
lines are all complete; ``graspdata status`` reads the last one.

Events: ``run_start``, ``stage_start``, ``task`` (one per executor task: an object, or
a chunk of an object's candidates, with its outcome or error), ``stage_end`` (seconds and
the stage's counts), ``error`` (an exception that stopped the run) and ``run_end``.
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import re
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

from graspdata.closing import Closing
from graspdata.executors import Executor, TaskResult

T = TypeVar("T")
R = TypeVar("R")

LOGS_DIR = "logs"
_NAME = re.compile(r"^run-(\d+)\.jsonl$")


def logs_dir(workdir: Path) -> Path:
    """``WORKDIR/logs``."""
    return Path(workdir) / LOGS_DIR


def run_logs(workdir: Path) -> list[Path]:
    """The run logs of a workdir, oldest first (by run number)."""
    folder = logs_dir(workdir)
    found = [(int(m.group(1)), p) for p in folder.glob("run-*.jsonl") if (m := _NAME.match(p.name))]
    return [path for _, path in sorted(found)]


def read_events(path: Path) -> list[dict[str, Any]]:
    """Every complete event of a run log (a torn last line is skipped)."""
    events = []
    for line in Path(path).read_text().splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return events


class RunLog(Closing):
    """An open run log; ``event`` appends one line and flushes it."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "x", encoding="utf-8")  # noqa: SIM115 - closed in close()
        self._start = time.perf_counter()

    @classmethod
    def create(cls, workdir: Path) -> RunLog:
        """The next ``run-<n>.jsonl`` of the workdir (never reuses a number)."""
        folder = logs_dir(workdir)
        folder.mkdir(parents=True, exist_ok=True)
        existing = run_logs(workdir)
        number = int(_NAME.match(existing[-1].name).group(1)) + 1 if existing else 1
        while True:
            try:
                return cls(folder / f"run-{number}.jsonl")
            except FileExistsError:  # another process took this number first
                number += 1

    def event(self, event: str, **fields: Any) -> None:
        """Write ``{"event": event, "time": ..., "elapsed_s": ..., **fields}``."""
        record = {
            "event": event,
            "time": datetime.datetime.now(datetime.UTC).isoformat(timespec="milliseconds"),
            "elapsed_s": round(time.perf_counter() - self._start, 3),
            **fields,
        }
        self._file.write(json.dumps(record, sort_keys=True, default=str) + "\n")
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


def _plain(value: Any) -> bool:
    if isinstance(value, str | int | float | bool) or value is None:
        return True
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return False


def task_fields(item: Any, result: TaskResult[Any]) -> dict[str, Any]:
    """What a task event says: which object (and candidate range), ok or error, outcome."""
    fields: dict[str, Any] = {"ok": result.ok}
    object_id = getattr(item, "object_id", None)
    if object_id is None and hasattr(item, "source"):
        object_id = getattr(item.source, "object_id", None)
    if object_id is not None:
        fields["object_id"] = object_id
    if hasattr(item, "start") and hasattr(item, "stop"):
        fields["candidates"] = [item.start, item.stop]
    if result.error is not None:
        fields["error"] = result.error
    value = result.value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for field in dataclasses.fields(value):
            attribute = getattr(value, field.name)
            if field.name not in fields and _plain(attribute):
                fields[field.name] = attribute
        record = getattr(value, "record", None)
        if isinstance(record, dict):  # the object stage: status and reason
            fields["status"] = record.get("status")
            if record.get("error"):
                fields["reason"] = record["error"]
    return fields


class ObservedExecutor(Executor):
    """Wraps an executor and logs every task result of one stage as it arrives."""

    def __init__(self, inner: Executor, log: RunLog, stage: str) -> None:
        self.inner = inner
        self.log = log
        self.stage = stage
        self.name = inner.name

    @property
    def workers(self) -> int:
        return self.inner.workers

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[TaskResult[R]]:
        for result in self.inner.map_unordered(fn, items):
            self.log.event("task", stage=self.stage, **task_fields(items[result.index], result))
            yield result

    def close(self) -> None:
        """The wrapped executor belongs to the caller; nothing to release here."""
