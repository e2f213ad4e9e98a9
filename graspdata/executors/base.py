"""The executor interface: how a stage runs many independent per-item tasks.

Stages describe *what* to compute per item (a picklable top-level function and
its inputs); executors decide *where* (this process, a local process pool, a
Ray cluster). A task's exception never aborts the others: it comes back as a
``TaskResult`` with ``error`` set, so the stage can record the failure and go on.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class TaskResult(Generic[R]):
    """Outcome of one task: ``value`` on success, else a one-line ``error``."""

    index: int
    value: R | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.error is None


DESCRIPTION_MAX_CHARS = 500


def describe_exception(exc: BaseException) -> str:
    """One-line description of an exception for tables and logs.

    Every line of the message, joined: MuJoCo's XML errors put the file and the element on
    the lines after "XML parse error 6:". A KeyError's own argument, not its repr (which
    quotes the whole message). Cut at ``DESCRIPTION_MAX_CHARS``.
    """
    text = str(exc.args[0]) if isinstance(exc, KeyError) and len(exc.args) == 1 else str(exc)
    message = " ".join(line.strip() for line in text.splitlines() if line.strip())
    if len(message) > DESCRIPTION_MAX_CHARS:
        message = message[: DESCRIPTION_MAX_CHARS - 1] + "…"
    return f"{type(exc).__name__}: {message}" if message else type(exc).__name__


class Executor(abc.ABC):
    """Runs ``fn(item)`` for every item, yielding results as they complete."""

    name: str = "executor"

    @property
    @abc.abstractmethod
    def workers(self) -> int:
        """How many tasks may run at once."""

    @abc.abstractmethod
    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[TaskResult[R]]:
        """Yield one ``TaskResult`` per item, in completion order."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release workers; the default holds nothing."""

    def abort(self) -> None:
        """Stop now (the run was interrupted): kill running tasks, drop queued ones.

        What the killed tasks had written under temporary names is removed; what they
        had finished stays, so the next run resumes from it.
        """
        self.close()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc_info: Any) -> None:
        if exc_type is not None and not issubclass(exc_type, Exception):
            self.abort()  # KeyboardInterrupt, a signal, SystemExit: do not wait for tasks
        else:
            self.close()
