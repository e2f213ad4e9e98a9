"""Run a stage's tasks on Ray: an existing cluster (``address``) or a local instance.

Ray is optional (``pip install 'graspdata[ray]'``) and never started implicitly: only an
executor built with ``--executor ray`` imports it, and only its first ``map_unordered``
connects. With an ``address`` (``auto``, ``ray://head:10001``, ``head:6379``) it joins
that cluster; without one it starts a local instance of ``workers`` CPUs and shuts it
down on ``close``. An instance that was already initialised in this process (a test's,
a notebook's) is used as it is and left running.

Each item is one Ray task (one CPU). The stages write their outputs into the workdir
from inside the task, so on a multi-node cluster WORKDIR must be on a filesystem every
node mounts at the same path, and every node needs graspdata installed in the same
environment. A task whose worker process dies (native crash, node lost, out of memory)
is retried ``max_retries`` times by Ray; an exception raised by the task is retried only
when it is one of ``retry_exceptions`` (``OSError`` by default: a shared filesystem
hiccup), since the stages' other exceptions are deterministic and would fail again.
Results come back as ``TaskResult`` exactly like the local executors', so the files a
stage writes do not depend on the executor.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from graspdata.executors.base import Executor, TaskResult, describe_exception

T = TypeVar("T")
R = TypeVar("R")

DEFAULT_MAX_RETRIES = 3
ABORT_WAIT_S = 5.0  # how long abort() waits for cancelled tasks before cancelling again


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise RuntimeError("--executor ray needs Ray: pip install 'graspdata[ray]'") from None
    return ray


def _call(fn: Callable[[T], R], item: T) -> R:
    """The Ray task: one stage function on one item (module level, so it pickles)."""
    return fn(item)


def init_keeping_signal_handlers(ray: Any, **options: Any) -> None:
    """``ray.init`` without losing the run's SIGTERM and SIGINT handlers.

    Ray installs its own (a ``sys.exit`` with a stack dump), which took the place of the
    runner's: a SIGTERM then left no ``interrupted`` event, no one-line message and the
    wrong exit status. Ray's shutdown still happens when the executor closes.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        ray.init(**options)
        return
    kept = {number: signal.getsignal(number) for number in (signal.SIGTERM, signal.SIGINT)}
    try:
        ray.init(**options)
    finally:
        for number, handler in kept.items():
            if handler is not None:
                signal.signal(number, handler)


class RayExecutor(Executor):
    """One Ray task per item, with Ray's retries for tasks whose worker died."""

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        workers: int | None = None,
        max_retries: int = DEFAULT_MAX_RETRIES,
        retry_exceptions: tuple[type[BaseException], ...] = (OSError,),
    ) -> None:
        if max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {max_retries}")
        self._ray = _import_ray()
        self._address = address
        self._requested_workers = workers
        self.max_retries = max_retries
        self.retry_exceptions = retry_exceptions
        self._owns_connection = False
        self._running: dict[Any, int] = {}  # in-flight task refs, cancelled by abort()

    def _connect(self) -> None:
        """Join ``address`` or start a local instance, unless Ray is already initialised."""
        ray = self._ray
        if ray.is_initialized():
            return
        if self._address is not None:
            init_keeping_signal_handlers(ray, address=self._address)
        else:
            init_keeping_signal_handlers(
                ray, num_cpus=self._requested_workers, include_dashboard=False
            )
        self._owns_connection = True

    @property
    def workers(self) -> int:
        """Tasks that may run at once: ``workers`` if given, else the cluster's CPUs."""
        if self._requested_workers is not None:
            return self._requested_workers
        self._connect()
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[TaskResult[R]]:
        if not items:
            return
        ray = self._ray
        self._connect()
        remote = ray.remote(_call).options(
            num_cpus=1,
            max_retries=self.max_retries,
            retry_exceptions=list(self.retry_exceptions),
        )
        fn_ref = ray.put(fn)
        window = 2 * self.workers  # queued work keeps every CPU busy; bounded memory
        pending = list(range(len(items)))
        pending.reverse()
        running = self._running
        while pending or running:
            while pending and len(running) < window:
                index = pending.pop()
                running[remote.remote(fn_ref, items[index])] = index
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                yield self._result(running.pop(ref), ref)

    def _result(self, index: int, ref: Any) -> TaskResult[Any]:
        exceptions = self._ray.exceptions
        try:
            return TaskResult(index, value=self._ray.get(ref))
        except exceptions.RayTaskError as error:  # the task raised; retried if transient
            cause = error.cause if error.cause is not None else error
            return TaskResult(index, error=describe_exception(cause))
        except exceptions.RayError as error:  # worker or node died, after max_retries
            reason = describe_exception(error)
            return TaskResult(
                index, error=f"worker died after {self.max_retries} retries ({reason})"
            )

    def abort(self) -> None:
        """Cancel every task still in flight (force: its worker is killed), then close.

        A cancel can miss a task whose worker is still starting; the tasks not ended
        after a short wait are cancelled once more.
        """
        refs = list(self._running)
        self._running.clear()
        for attempt in range(2):
            for ref in refs:
                try:
                    self._ray.cancel(ref, force=True)
                except Exception:  # noqa: BLE001 - already finished, or the cluster is gone
                    pass
            if attempt == 0 and refs:
                try:
                    _, refs = self._ray.wait(refs, num_returns=len(refs), timeout=ABORT_WAIT_S)
                except Exception:  # noqa: BLE001 - the cluster is gone: nothing left to stop
                    refs = []
        self.close()

    def close(self) -> None:
        """Disconnect (and stop a local instance) if this executor connected."""
        if self._owns_connection:
            self._ray.shutdown()
            self._owns_connection = False
