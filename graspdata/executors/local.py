"""Executors on this machine: inline (one worker) and a process pool."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

from graspdata.atomic import remove_in_progress
from graspdata.executors.base import Executor, TaskResult, describe_exception

T = TypeVar("T")
R = TypeVar("R")


# How often a worker checks that the process that started it still lives (s), and how
# long a stopped worker may take to clean up before it is killed (s).
PARENT_POLL_S = 0.5
ABORT_GRACE_S = 2.0


def _worker_init(parent_pid: int) -> None:
    """Set up a pool worker: the parent alone decides when to stop.

    Ctrl-C reaches every process of the terminal's group, so workers ignore SIGINT and
    the parent stops them. SIGTERM (from the parent's abort, or a scheduler) removes what
    the worker was writing and exits at once. A thread watches the parent: when it is
    gone (SIGKILL, a crash), the worker does the same within ``PARENT_POLL_S``.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_worker)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()


def _stop_worker(signum: int = signal.SIGTERM, frame: object = None) -> None:
    remove_in_progress()
    os._exit(128 + signum)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    _stop_worker()


def default_workers() -> int:
    """Cores this process may use (respects CPU affinity and cgroup pinning)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - non-Linux
        return max(1, os.cpu_count() or 1)


class InlineExecutor(Executor):
    """Runs tasks one after another in this process (debuggable, no pickling)."""

    name = "inline"

    @property
    def workers(self) -> int:
        return 1

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[TaskResult[R]]:
        for index, item in enumerate(items):
            try:
                yield TaskResult(index, value=fn(item))
            except Exception as exc:  # noqa: BLE001 - a task's failure is data
                yield TaskResult(index, error=describe_exception(exc))


# What a task whose worker died is told: the usual causes, and the one a script can fix.
WORKER_DIED = (
    "worker process died (a native crash, out of memory, or a worker that could not start: "
    "a script that calls graspdata at its top level needs if __name__ == '__main__':)"
)


class LocalProcessExecutor(Executor):
    """A pool of ``spawn``-ed worker processes.

    ``spawn`` (not ``fork``) because MuJoCo, torch and the progress display hold
    threads and native state that a forked child must not inherit. A worker that
    dies (segfault in a native library, out of memory) breaks every task in
    flight; those are re-run one at a time on a fresh pool, so only the task that
    kills its worker again fails and all others complete.
    """

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self._workers = max(1, workers or default_workers())
        self._pool: ProcessPoolExecutor | None = None

    @property
    def workers(self) -> int:
        return self._workers

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            context = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(
                max_workers=self._workers,
                mp_context=context,
                initializer=_worker_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[TaskResult[R]]:
        pending = list(range(len(items)))
        pending.reverse()
        suspects: list[int] = []  # tasks in flight when a worker died
        running: dict[Future[R], int] = {}
        while pending or running or suspects:
            if suspects and not running:
                # Re-run each suspect alone: if the pool breaks now, it was the culprit.
                yield self._run_isolated(fn, items, suspects.pop())
                continue
            while not suspects and pending and len(running) < 2 * self._workers:
                index = pending.pop()
                try:
                    future = self._get_pool().submit(fn, items[index])
                except BrokenProcessPool:  # a worker died before any of its futures said so
                    pending.append(index)  # never started
                    suspects.extend(running.values())
                    running.clear()
                    self.close()
                    break
                running[future] = index
            if not running:
                continue
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                index = running.pop(future)
                try:
                    yield TaskResult(index, value=future.result())
                except BrokenProcessPool:
                    suspects.append(index)
                except Exception as exc:  # noqa: BLE001 - a task's failure is data
                    yield TaskResult(index, error=describe_exception(exc))
            if suspects and running:
                suspects.extend(running.values())  # the dead pool fails them all
                running.clear()
            if suspects:
                self.close()

    def _run_isolated(self, fn: Callable[[T], R], items: Sequence[T], index: int) -> TaskResult[R]:
        try:
            return TaskResult(index, value=self._get_pool().submit(fn, items[index]).result())
        except BrokenProcessPool:
            self.close()
            return TaskResult(index, error=WORKER_DIED)
        except Exception as exc:  # noqa: BLE001 - a task's failure is data
            return TaskResult(index, error=describe_exception(exc))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def abort(self) -> None:
        """SIGTERM every worker (each removes its temporary files and exits), kill the
        ones still alive after ``ABORT_GRACE_S``, drop the queued tasks."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        processes = list((getattr(pool, "_processes", None) or {}).values())
        for process in processes:
            if process.is_alive():
                process.terminate()
        deadline = time.monotonic() + ABORT_GRACE_S
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(1.0)
        pool.shutdown(wait=False, cancel_futures=True)
