"""``StreamLoader``: a DataLoader over an ``ExperienceStream`` that can resume mid-epoch.

With ``num_workers > 0`` the stream is iterated by copies in the worker processes, so
only the consumer knows how far the epoch got. The loader counts the samples of every
batch it hands out and saves that count with the stream's configuration (the
approach of mosaicml-streaming's ``StreamingDataLoader``). It picks the DataLoader
arguments that keep the stream's guarantees: ``batch_size=None`` for a batched
stream; ``batch_size=loader_batch_size`` and ``collate_grasps`` for a per-sample one.

A batched stream's workers send ``batches_per_transfer`` consecutive batches at a time
(by default about 8 MiB of them, ``default_batches_per_transfer``),
packed in one shared-memory buffer (``graspdata.stream.transfer``). A background
thread of the trainer's process copies each transfer out and makes its batches'
tensors, so the training loop only takes them; with ``pin_memory=True`` the
DataLoader's pin thread does the copy, into page-locked memory. Workers started by
``fork`` fill slots made before the fork (``TransferChannel``'s arena), which the
next iteration of the process reuses once an epoch ended cleanly. ``prefetch_factor``
counts batches per worker, as in a plain DataLoader, rounded up to whole transfers.

With workers, ``persistent_workers`` defaults to True (a plain DataLoader's default is
False): the workers outlive the epoch, and the stream keeps its epoch and resume point in
shared memory (``share_progress``), so a ``set_epoch`` or ``load_state_dict`` reaches the
workers' copies when the next iteration starts, a stream setting replaced between epochs
restarts them, and each epoch is exact-once and resumable as with fresh workers.
``persistent_workers=False`` starts them afresh every epoch, as a DataLoader does;
``close()`` stops kept workers.
"""

from __future__ import annotations

import collections
import threading
from collections.abc import Iterator
from typing import Any

import torch
from torch.utils.data import DataLoader

from graspdata.closing import Closing
from graspdata.stream.collate import batch_to_numpy, collate_grasps
from graspdata.stream.stream import ExperienceStream
from graspdata.stream.transfer import PackedBatches, TransferChannel

# Bytes a worker sends at a time by default (whole batches, at least one). Larger turns
# cost fewer hand-offs: at 512 samples a batch, 16 batches a transfer gave 2 persistent
# workers 0.89-0.94x the in-process rate, 64 gave 1.07x (docs/benchmarks.md).
TRANSFER_BYTES = 8 << 20
# A sample's bytes besides clouds: pose, angles, labels, indices, ids (232 B measured).
SAMPLE_BYTES = 256
POINT_BYTES = 12  # float32 x, y, z


def batch_bytes(stream: ExperienceStream) -> int:
    """About the bytes of one batch of a batched ``stream``, from the layout.

    A batch holds a cloud of the release's points per experience it spans (two at an
    ordered stream's experience boundary; up to one per sample in the IID view), or per
    sample with ``clouds="per_sample"`` (12.6 MB a batch of 512 at 2048 points).
    """
    assert stream.batch_size is not None
    cloud_bytes = stream.release.manifest.counts.points_per_cloud * POINT_BYTES
    if stream.clouds == "per_sample":
        clouds = stream.batch_size
    elif stream.iid:
        clouds = min(stream.batch_size, len(stream.experiences))
    else:
        clouds = 2
    return stream.batch_size * SAMPLE_BYTES + clouds * cloud_bytes


def default_batches_per_transfer(stream: ExperienceStream) -> int:
    """Whole batches of a batched ``stream`` in about ``TRANSFER_BYTES`` (at least one)."""
    return max(1, TRANSFER_BYTES // batch_bytes(stream))


class StreamLoader(DataLoader, Closing):
    """``DataLoader(stream, ...)`` with ``state_dict``/``load_state_dict``."""

    def __init__(
        self,
        stream: ExperienceStream,
        num_workers: int = 0,
        *,
        batches_per_transfer: int | None = None,
        **kwargs: Any,
    ) -> None:
        for fixed in ("batch_size", "shuffle", "sampler", "batch_sampler", "collate_fn"):
            if fixed in kwargs:
                raise ValueError(f"{fixed} is set by the stream, not the loader")
        if batches_per_transfer is not None and batches_per_transfer < 1:
            raise ValueError(f"batches_per_transfer must be >= 1, got {batches_per_transfer}")
        if num_workers > 0:
            # Unlike DataLoader's (False), the default keeps the workers over epochs: their
            # epoch and resume point follow the stream through shared memory, a replaced
            # setting restarts them (``__iter__``), and a restart every epoch would cost the
            # workers' start each time (docs/benchmarks.md).
            kwargs.setdefault("persistent_workers", True)
        if kwargs.get("persistent_workers") and num_workers > 0:
            stream.share_progress()  # before the workers copy the stream
        in_workers = num_workers > 0
        self.batches_per_transfer = 0
        if stream.batch_size is None:
            batch_size: int | None = stream.block_size
            collate = collate_grasps_packed if in_workers else collate_grasps
        else:
            batch_size, collate = None, _unchanged
            if in_workers:
                default = default_batches_per_transfer(stream)
                self.batches_per_transfer = batches_per_transfer or default
                prefetch_batches = kwargs.get("prefetch_factor") or 2
                kwargs["prefetch_factor"] = -(-prefetch_batches // self.batches_per_transfer)
        super().__init__(
            stream, batch_size=batch_size, num_workers=num_workers, collate_fn=collate, **kwargs
        )
        self.stream = stream
        self.samples_consumed = 0
        self._changes_seen = stream._changes  # the stream's set_epoch/load_state_dict count
        self._channel: TransferChannel | None = None
        self._feeder: _Feeder | None = None
        self._fresh_workers: Any = None  # a fresh iteration's DataLoader iterator
        self._worker_settings: dict[str, Any] = {}

    def __iter__(self) -> Iterator[Any]:
        if self._feeder is not None:  # an earlier iteration left unfinished
            self._feeder.stop()
            self._feeder = None
        self.samples_consumed = self.stream.start_position
        self._changes_seen = self.stream._changes
        settings = _settings(self.stream)
        if self._iterator is not None and not _same_settings(settings, self._worker_settings):
            self.close()  # the kept workers copied the stream as it was: start new ones
        self._worker_settings = settings
        self.stream.publish_progress()  # this iteration's epoch and start, for kept workers
        if self.batches_per_transfer and (self._channel is None or not self.persistent_workers):
            self._channel = self._new_channel()  # for the workers about to start
        if self.num_workers > 0:  # parsed once here, not in every worker of every epoch
            for relpath in sorted({e.grasps_file for e in self.stream.experiences}):
                self.stream.release.parquet_footer(relpath)
        self.stream._batches_per_transfer = self.batches_per_transfer
        self.stream._transfer = self._channel
        try:
            items: Iterator[Any] = super().__iter__()  # starts the workers with a stream copy
        finally:
            self.stream._batches_per_transfer, self.stream._transfer = 0, None
        workers = items if not self.persistent_workers else None  # this iteration's alone
        self._fresh_workers = workers
        channel, feeder = self._channel, None  # this iteration's, whatever a later one sets
        pinning = self.pin_memory and torch.accelerator.is_available()
        if self.num_workers > 0 and not pinning:  # with pinning, the pin thread does this
            feeder = self._feeder = _Feeder(items)
            items = iter(feeder)
        try:
            for item in items:
                for batch in item if isinstance(item, PackedBatches | list) else (item,):
                    self.samples_consumed += len(batch["experience"])
                    yield batch
            if self.stream._changes == self._changes_seen:
                self.stream.resume_done()
            if channel is not None and not self.persistent_workers:
                channel.recycle()  # every worker finished: its arena serves the next
                if self._channel is channel:
                    self._channel = None
        finally:
            if feeder is not None:
                feeder.stop()
                if self._feeder is feeder:
                    self._feeder = None
            # Fresh workers stop with their iteration, however it ends: after a worker's
            # error the trainer's traceback kept the iterator, and the next epoch's forks
            # inherited it ("can only test a child process" at their exit, 10 s waits).
            _shut_down(workers)
            if self._fresh_workers is workers:
                self._fresh_workers = None

    def _new_channel(self) -> TransferChannel:
        """A channel whose arena holds each worker's slots in flight, for forked workers.

        In flight per worker: the transfers the DataLoader prefetches, the one being
        filled and the one being copied out. A larger transfer gets a named slot.
        """
        context = self.multiprocessing_context or torch.multiprocessing
        if context.get_start_method() != "fork":
            return TransferChannel(self.num_workers)
        assert self.prefetch_factor is not None
        nbytes = self.batches_per_transfer * batch_bytes(self.stream)
        return TransferChannel(self.num_workers, self.prefetch_factor + 2, nbytes + nbytes // 4)

    def close(self) -> None:
        """Stop the workers this loader keeps between epochs, now.

        A kept loader holds its workers (processes, memory, pipes) until it is dropped;
        close the ones a trainer keeps but no longer iterates (one per experience, say).
        Iterating a closed loader starts new workers.
        """
        if self._feeder is not None:
            self._feeder.stop(_CLOSED)
            self._feeder = None
        iterator, self._iterator = self._iterator, None
        _shut_down(iterator)
        _shut_down(self._fresh_workers)
        self._fresh_workers = None
        if self._channel is not None and iterator is not None:
            self._channel.recycle()  # its workers are gone: its arena serves the next
        self._channel = None

    def state_dict(self) -> dict[str, Any]:
        """Where the next iteration would resume.

        The stream's state with the samples this loader has handed out this epoch; after
        a ``set_epoch`` or ``load_state_dict`` since the iteration began (a change for the
        next iteration), that new epoch and resume point.
        """
        if self.stream._changes != self._changes_seen:
            return self.stream.state_dict(samples_consumed=self.stream.start_position)
        return self.stream.state_dict(samples_consumed=self.samples_consumed)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue after the saved samples on the next iteration."""
        self.stream.load_state_dict(state)


_END = object()
_REPLACED = "this StreamLoader iteration was replaced by a newer iteration of the same loader"
_CLOSED = "this StreamLoader was closed during the iteration"


def _shut_down(iterator: Any) -> None:
    """Stop a DataLoader iterator's workers now (None, or one without workers: nothing)."""
    shutdown = getattr(iterator, "_shutdown_workers", None)
    if shutdown is not None:
        shutdown()


def _settings(stream: ExperienceStream) -> dict[str, Any]:
    """What a worker's copy of ``stream`` reads besides the epoch and the resume point."""
    return {k: v for k, v in vars(stream).items() if not k.startswith("_") and k != "epoch"}


def _same_settings(now: dict[str, Any], before: dict[str, Any]) -> bool:
    """Every setting is the same object or equal (a comparison that fails counts as changed)."""
    if now.keys() != before.keys():
        return False
    for key, value in now.items():
        if value is before[key]:
            continue
        try:
            if not bool(value == before[key]):
                return False
        except (TypeError, ValueError):  # e.g. arrays: no single truth value
            return False
    return True


class _Feeder:
    """Receives the workers' transfers and copies them out beside the training loop.

    What the DataLoader's pin thread does when it pins, for loaders that do not pin:
    receiving a transfer, copying it out of its slot (about 1 ms per transfer here) and
    making its batches' tensors then run while the trainer's step runs, not in its
    loop. Up to ``READY_TRANSFERS`` wait ready, each a list of batches.

    When they are all waiting, this thread looks again every ``POLL_S`` instead of being
    woken by the trainer's take: woken then, it ran its 1-2 ms of Python (the DataLoader's
    receive, the copy) just as the trainer's thread wanted the GIL back, and the training
    loop waited 1.5-2 ms at every transfer (docs/benchmarks.md, Streaming).
    """

    READY_TRANSFERS = 2
    POLL_S = 0.002

    def __init__(self, items: Iterator[Any]) -> None:
        self._ready: collections.deque[Any] = collections.deque()
        self._arrived = threading.Condition()
        self._stopping = threading.Event()
        self._thread = threading.Thread(
            target=self._run, args=(items,), name="graspdata-transfer", daemon=True
        )
        self._thread.start()

    def _run(self, items: Iterator[Any]) -> None:
        try:
            for item in items:
                self._put(list(item.take()) if isinstance(item, PackedBatches) else item)
                if self._stopping.is_set():
                    return
            self._put(_END)
        except BaseException as error:  # handed to the trainer's loop, which raises it
            self._put(_Failure(error))

    def _put(self, item: Any) -> None:
        while len(self._ready) >= self.READY_TRANSFERS:
            if self._stopping.wait(self.POLL_S):
                return
        with self._arrived:
            self._ready.append(item)
            self._arrived.notify()

    def __iter__(self) -> Iterator[Any]:
        while True:
            if not self._ready:
                with self._arrived:
                    self._arrived.wait_for(lambda: bool(self._ready))
            item = self._ready.popleft()
            if item is _END:
                return
            if isinstance(item, _Failure):
                raise item.error
            yield item

    def stop(self, reason: str = _REPLACED) -> None:
        """Stop receiving (the iteration ended or was abandoned) and wait for the thread.

        An iteration still waiting on it then fails with ``reason`` instead of waiting
        for ever: an earlier iteration that a newer one replaced, or a closed loader's.
        """
        self._stopping.set()
        self._thread.join()
        with self._arrived:
            self._ready.clear()
            self._ready.append(_Failure(RuntimeError(reason)))
            self._arrived.notify()


class _Failure:
    def __init__(self, error: BaseException) -> None:
        self.error = error


def collate_grasps_packed(samples: list[dict[str, Any]]) -> PackedBatches:
    """``collate_grasps`` in a worker: the batch packed for one transfer."""
    return PackedBatches.pack([batch_to_numpy(collate_grasps(samples))], inline=True)


def _unchanged(batch: Any) -> Any:
    """The batched stream's batches are complete: no collation (picklable for workers)."""
    return batch
