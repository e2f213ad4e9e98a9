"""Moving batches from DataLoader workers to the trainer's process, cheaply.

A worker that sends each 512-sample batch as its own message costs the trainer's
process more than the batch is worth: a pickled copy through a 64 kB pipe, a queue
round trip and the loader's bookkeeping per batch; a fresh shared-memory segment per
message costs the worker 2–5 ms (``docs/benchmarks.md#streaming``). So:

- ``PackedBatches`` holds several consecutive batches in one flat byte buffer, with
  their layout; iterating it gives the batches (tensors, and numpy arrays for
  strings, as ``batch_to_torch`` makes them);
- ``TransferChannel`` gives each worker a pool of shared-memory buffers that it
  reuses: a message names the slot (and carries the buffer only the first time the
  trainer's process sees it). The trainer's process copies the slot out, into
  page-locked memory when the DataLoader's pin thread asks (``pin_memory``), and
  hands the slot back through a pipe. A worker that finds no free slot makes a new
  one, so it never waits for the trainer;
- a new epoch of a worker frees all its slots: the DataLoader drops what was still
  in flight from an abandoned epoch without reading it.

Per-sample streams (``collate_grasps`` in the workers) send their batch buffer inside
the message, as numpy bytes.
"""

from __future__ import annotations

import functools
import multiprocessing
import secrets
import weakref
from collections.abc import Iterator, Mapping, Sequence
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import torch

# Byte alignment of every array in the buffer (enough for any dtype's view).
_ALIGN = 64

# One array's place in a buffer: byte offset, numpy dtype string, shape.
ArraySlot = tuple[int, str, tuple[int, ...]]
Layout = dict[str, ArraySlot]

# Channels alive in this process, by token: a received message finds its pool here.
_CHANNELS: weakref.WeakValueDictionary[str, TransferChannel] = weakref.WeakValueDictionary()


@functools.cache
def _numpy_dtype(dtype_str: str) -> np.dtype:
    return np.dtype(dtype_str)


def plan(batches: Sequence[Mapping[str, Any]]) -> tuple[list[Layout], int]:
    """Where each array of ``batches`` goes in one buffer, and the buffer's size in bytes."""
    layouts: list[Layout] = []
    offset = 0
    for batch in batches:
        layout: Layout = {}
        for name, value in batch.items():
            offset = -(-offset // _ALIGN) * _ALIGN
            layout[name] = (offset, value.dtype.str, tuple(value.shape))
            offset += value.nbytes
        layouts.append(layout)
    return layouts, offset


def fill(buffer: torch.Tensor, batches: Sequence[Mapping[str, Any]], layouts: list[Layout]) -> None:
    """Copy the arrays of ``batches`` into ``buffer`` at their planned offsets."""
    raw = buffer.numpy()
    for batch, layout in zip(batches, layouts, strict=True):
        for name, (offset, _, _) in layout.items():
            array = np.ascontiguousarray(batch[name])
            raw[offset : offset + array.nbytes] = array.reshape(-1).view(np.uint8)


class PackedBatches:
    """Consecutive batches in one byte buffer; iterate for the batches.

    ``buffer`` is a uint8 tensor (here or in shared memory), a numpy array (a message
    that carries its bytes), or None (a message naming a pooled slot the trainer's
    process already knows). ``slot`` is ``(channel, pool, worker, slot, nbytes)`` for
    a pooled message.
    """

    def __init__(
        self,
        buffer: torch.Tensor | np.ndarray | None,
        layouts: list[Layout],
        slot: tuple[str, str, int, int, int] | None = None,
    ) -> None:
        self.buffer = buffer
        self.layouts = layouts
        self.slot = slot

    @classmethod
    def pack(cls, batches: Sequence[Mapping[str, Any]], inline: bool = False) -> PackedBatches:
        """``batches`` (dicts of numpy arrays) copied into one new buffer.

        ``inline``: the buffer as a numpy array, whose bytes travel inside a message.
        """
        layouts, nbytes = plan(batches)
        buffer = torch.empty(nbytes, dtype=torch.uint8)
        fill(buffer, batches, layouts)
        return cls(buffer.numpy() if inline else buffer, layouts)

    def __len__(self) -> int:
        return len(self.layouts)

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self.slot is not None and self.buffer is not None:  # a slot seen the first time
            channel = _CHANNELS.get(self.slot[0])
            if channel is not None:
                channel.received[self.slot[1], self.slot[3]] = self.buffer
            self.buffer = None

    def take(self, pinned: bool = False) -> PackedBatches:
        """These batches in this process's own memory (page-locked when ``pinned``).

        A pooled slot is copied out and handed back to its worker; a buffer that is
        this process's already is used as it is, or pinned.
        """
        if self.slot is None:
            buffer = self.buffer
            if isinstance(buffer, np.ndarray):
                buffer = torch.from_numpy(buffer)
            assert buffer is not None
            return PackedBatches(buffer.pin_memory() if pinned else buffer, self.layouts)
        channel_token, pool, worker, slot, nbytes = self.slot
        channel = _CHANNELS.get(channel_token)
        if channel is None:
            raise RuntimeError("a transfer arrived for a loader iteration that has ended")
        copy = torch.empty(nbytes, dtype=torch.uint8, pin_memory=pinned)
        # numpy's copy runs on this thread; torch's would start intra-op threads, which
        # spin against the workers on a machine with few cores (5 ms instead of 0.1 ms).
        np.copyto(copy.numpy(), channel.received[pool, slot].numpy()[:nbytes])
        channel.release(worker, pool, slot)
        return PackedBatches(copy, self.layouts)

    def pin_memory(self, device: Any = None) -> PackedBatches:
        """The batches in page-locked memory, with one copy.

        The DataLoader's pin thread calls this (``pin_memory=True``), so pinning runs
        beside the training loop, not in it.
        """
        del device  # the current accelerator's, as for a tensor
        return self.take(pinned=True)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        """The batches in order: tensors (views of the buffer), string arrays as numpy."""
        local = self if isinstance(self.buffer, torch.Tensor) and self.slot is None else self.take()
        buffer = local.buffer
        assert isinstance(buffer, torch.Tensor)
        raw = buffer.numpy()
        for layout in self.layouts:
            batch: dict[str, Any] = {}
            for name, (offset, dtype_str, shape) in layout.items():
                array = np.ndarray(shape, _numpy_dtype(dtype_str), raw, offset)
                batch[name] = array if array.dtype.kind in "US" else torch.from_numpy(array)
            yield batch


class _WorkerPool:
    """A worker's shared-memory buffers and which of them the trainer has handed back."""

    def __init__(self, returns: Connection) -> None:
        self.token = secrets.token_hex(8)
        self.returns = returns
        self.buffers: list[torch.Tensor] = []
        self.free: list[bool] = []

    def new_epoch(self) -> None:
        """Every slot free: what an abandoned epoch left in flight is never read."""
        self._collect()
        self.free = [True] * len(self.buffers)

    def _collect(self) -> None:
        while self.returns.poll():
            pool, slot = self.returns.recv_bytes().decode().split(":")
            if pool == self.token:
                self.free[int(slot)] = True

    def acquire(self, nbytes: int) -> tuple[int, bool]:
        """A free slot of at least ``nbytes`` and whether its buffer is new."""
        self._collect()
        for slot, buffer in enumerate(self.buffers):
            if self.free[slot] and buffer.numel() >= nbytes:
                self.free[slot] = False
                return slot, False
        # By name, not by file descriptor: a descriptor costs a socket round trip per
        # message. Only this worker process sends tensors.
        torch.multiprocessing.set_sharing_strategy("file_system")
        storage = torch.UntypedStorage._new_shared(nbytes + nbytes // 4)  # room to vary
        buffer = torch.empty(0, dtype=torch.uint8).set_(storage)
        replace = next((s for s, free in enumerate(self.free) if free), None)
        if replace is None:
            self.buffers.append(buffer)
            self.free.append(False)
            return len(self.buffers) - 1, True
        self.buffers[replace], self.free[replace] = buffer, False
        return replace, True


class TransferChannel:
    """The slot pools of one loader's workers and the pipes that hand slots back.

    Made in the trainer's process before the workers start; each worker uses its copy
    (``pack`` in the worker), the trainer's process ``received`` and ``release``.
    """

    def __init__(self, num_workers: int) -> None:
        self.token = secrets.token_hex(8)
        pipes = [multiprocessing.Pipe(duplex=False) for _ in range(num_workers)]
        self._returns = [receiver for receiver, _ in pipes]
        self._senders = [sender for _, sender in pipes]
        self.received: dict[tuple[str, int], torch.Tensor] = {}
        self._pool: _WorkerPool | None = None
        _CHANNELS[self.token] = self

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "received": {}, "_pool": None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def start_epoch(self, worker: int) -> None:
        """Called by worker ``worker`` as its epoch begins."""
        if self._pool is None:
            self._pool = _WorkerPool(self._returns[worker])
        self._pool.new_epoch()

    def pack(self, worker: int, batches: Sequence[Mapping[str, Any]]) -> PackedBatches:
        """``batches`` in a pooled slot of worker ``worker`` (in the worker process)."""
        if self._pool is None:
            self.start_epoch(worker)
        assert self._pool is not None
        layouts, nbytes = plan(batches)
        slot, new = self._pool.acquire(nbytes)
        buffer = self._pool.buffers[slot]
        fill(buffer, batches, layouts)
        key = (self.token, self._pool.token, worker, slot, nbytes)
        return PackedBatches(buffer if new else None, layouts, key)

    def release(self, worker: int, pool: str, slot: int) -> None:
        """Hand a slot back to its worker (in the trainer's process)."""
        self._senders[worker].send_bytes(f"{pool}:{slot}".encode())
