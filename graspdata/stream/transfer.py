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
- for workers started by ``fork`` the channel makes each worker's first slots before
  the fork, as anonymous shared memory both processes map (``arena``): no segment is
  created, named or attached per epoch. A loader iteration that ended cleanly hands
  those regions on to the next channel of the process (``recycle``), whose fresh
  workers then find their pages already there. A fresh worker used to spend about
  50 ms of each epoch creating and first-touching a dozen named segments
  (``docs/benchmarks.md#streaming``);
- the trainer's process copies a transfer into a buffer it keeps and reuses once no
  batch refers to it (``_copy_buffer``), and makes the batches' tensors as torch views
  of that copy, one ``split`` per array name (``plan`` puts each name's arrays one after
  another);
- a new epoch of a worker frees all its slots: the DataLoader drops what was still
  in flight from an abandoned epoch without reading it.

Per-sample streams (``collate_grasps`` in the workers) send their batch buffer inside
the message, as numpy bytes.
"""

from __future__ import annotations

import contextlib
import functools
import math
import mmap
import multiprocessing
import os
import secrets
import sys
import threading
import weakref
from collections.abc import Iterator, Mapping, Sequence
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import torch

# Byte alignment of each name's run of arrays in the buffer; within a run every array is
# aligned to its own item size (enough for any dtype's view).
_ALIGN = 64

# One array's place in a buffer: byte offset, numpy dtype string, shape.
ArraySlot = tuple[int, str, tuple[int, ...]]
Layout = dict[str, ArraySlot]

# Channels alive in this process, by token: a received message finds its pool here.
_CHANNELS: weakref.WeakValueDictionary[str, TransferChannel] = weakref.WeakValueDictionary()

# The pool name of a message whose slot is in the channel's pre-fork arena.
ARENA = "arena"
# Arena regions of channels whose iteration ended cleanly, kept for the next channel of
# this process (their pages stay allocated), at most ``_SPARE_BYTES`` of them.
_SPARE_REGIONS: list[mmap.mmap] = []
_SPARE_BYTES = 256 << 20

# Buffers that transfers are copied out into, reused once no batch refers to them: a new
# 8 MiB buffer costs ~4.5 ms of page faults here, a reused one ~0.6 ms for the copy. At
# most ``_COPY_BUFFERS_KEPT`` of them and ``_COPY_BYTES_KEPT`` in all.
_COPY_BUFFERS: list[torch.Tensor] = []
_COPY_BUFFERS_KEPT = 8
_COPY_BYTES_KEPT = 256 << 20
_COPY_LOCK = threading.Lock()
_storage_use_count = getattr(torch._C, "_storage_Use_Count", None)


def release_cached_memory() -> None:
    """Drop the copy buffers and spare transfer regions this process keeps for reuse.

    Loaders keep up to 256 MiB of each between iterations; a trainer that is done with
    its loaders can give that memory back (what batches still refer to stays valid).
    """
    with _COPY_LOCK:
        _COPY_BUFFERS.clear()
    _SPARE_REGIONS.clear()


def _forget_after_fork() -> None:
    """In a forked child: its parent's spare regions are shared pages, not its own."""
    global _COPY_LOCK
    _COPY_LOCK = threading.Lock()  # the parent may have held it while forking
    _COPY_BUFFERS.clear()
    _SPARE_REGIONS.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_after_fork)


def _copy_buffer(nbytes: int) -> torch.Tensor:
    """``nbytes`` of this process's memory for a copy, in a kept buffer no batch uses.

    Without torch's storage count (a private function) nothing is kept or reused.
    """
    with _COPY_LOCK:
        _COPY_BUFFERS[:] = [b for b in _COPY_BUFFERS if not b.untyped_storage().is_shared()]
        free = [i for i in range(len(_COPY_BUFFERS)) if _unreferenced(i)]
        fitting = [i for i in free if _COPY_BUFFERS[i].numel() >= nbytes]
        if fitting:
            return _COPY_BUFFERS[fitting[0]][:nbytes]
        buffer = torch.empty(nbytes + nbytes // 4, dtype=torch.uint8)  # room to vary
        if free and len(_COPY_BUFFERS) >= _COPY_BUFFERS_KEPT:  # a free one too small
            del _COPY_BUFFERS[min(free, key=lambda i: _COPY_BUFFERS[i].numel())]
        kept = sum(b.numel() for b in _COPY_BUFFERS)
        if (
            _storage_use_count is not None
            and len(_COPY_BUFFERS) < _COPY_BUFFERS_KEPT
            and kept + buffer.numel() <= _COPY_BYTES_KEPT
        ):
            _COPY_BUFFERS.append(buffer)
        return buffer[:nbytes]


def _references(buffers: list[torch.Tensor], index: int) -> tuple[int, int, int]:
    """(storage use count, references to the storage object, to the tensor) of a buffer.

    A batch's tensors share the buffer's storage; its string arrays refer to a slice of
    it; a caller may hold the storage object itself (``untyped_storage()`` returns the
    same object while one is alive). Read through the list, so that the caller's frames
    add nothing to the counts.
    """
    assert _storage_use_count is not None
    storage = buffers[index].untyped_storage()
    counts = _storage_use_count(storage._cdata), sys.getrefcount(storage)
    return (*counts, sys.getrefcount(buffers[index]))


def _unreferenced(index: int) -> bool:
    """Whether only the kept list refers to copy buffer ``index``."""
    if _storage_use_count is None:
        return False
    return _references(_COPY_BUFFERS, index) == _UNREFERENCED


def _unreferenced_counts() -> tuple[int, int, int]:
    """``_references`` of a buffer that only a list holds, measured on this interpreter."""
    if _storage_use_count is None:
        return (-1, -1, -1)
    return _references([torch.empty(1, dtype=torch.uint8)], 0)


_UNREFERENCED = _unreferenced_counts()


@functools.cache
def _torch_dtype(dtype: np.dtype) -> torch.dtype:
    return torch.from_numpy(np.empty(0, dtype)).dtype


def _shared_region(nbytes: int) -> mmap.mmap:
    """A spare region of at least ``nbytes``, else a new anonymous shared mapping.

    Spares too small for this channel are dropped: they are of an earlier loader's size.
    """
    for index, region in enumerate(_SPARE_REGIONS):
        if len(region) >= nbytes:
            return _SPARE_REGIONS.pop(index)
    _SPARE_REGIONS.clear()
    return mmap.mmap(-1, nbytes, flags=mmap.MAP_SHARED)  # inherited by forked children


@functools.cache
def _numpy_dtype(dtype_str: str) -> np.dtype:
    return np.dtype(dtype_str)


def plan(batches: Sequence[Mapping[str, Any]]) -> tuple[list[Layout], int]:
    """Where each array of ``batches`` goes in one buffer, and the buffer's size in bytes.

    The arrays of one name follow each other, batch after batch, in one run aligned at
    its start: the receiver then makes a name's tensors for all the batches with one
    ``split`` of one view (``batch_views``) instead of one view per array.
    """
    names = list(dict.fromkeys(name for batch in batches for name in batch))
    layouts: list[Layout] = [{} for _ in batches]
    offset = 0
    for name in names:
        offset = -(-offset // _ALIGN) * _ALIGN
        for batch, layout in zip(batches, layouts, strict=True):
            if name in batch:
                value = batch[name]
                itemsize = max(1, value.dtype.itemsize)  # a run of one dtype adds no padding
                offset = -(-offset // itemsize) * itemsize
                layout[name] = (offset, value.dtype.str, tuple(value.shape))
                offset += value.nbytes
    return layouts, offset


def batch_views(buffer: torch.Tensor, layouts: Sequence[Layout]) -> list[dict[str, Any]]:
    """The batches laid out by ``plan`` in ``buffer``: tensor views, string arrays as numpy.

    A name whose arrays form one run of one dtype and row shape is one view split into
    the batches' rows; any other array gets a view of its own. The tensors are torch
    views, not ``from_numpy`` ones: freeing a tensor over numpy memory releases the GIL,
    which made the trainer's loop wait on the transfer thread once per transfer.
    """
    batches: list[dict[str, Any]] = [{} for _ in layouts]
    names = list(dict.fromkeys(name for layout in layouts for name in layout))
    raw: np.ndarray | None = None
    for name in names:
        places = [layout.get(name) for layout in layouts]
        run = _run(places)
        if run is not None:
            offset, dtype, rows, row_shape = run
            whole = _tensor_view(buffer, offset, dtype, (sum(rows), *row_shape))
            for batch, piece in zip(batches, whole.split(rows), strict=True):
                batch[name] = piece
            continue
        for batch, place in zip(batches, places, strict=True):
            if place is None:
                continue
            offset, dtype_str, shape = place
            dtype = _numpy_dtype(dtype_str)
            if dtype.kind in "US":
                raw = buffer.numpy() if raw is None else raw
                batch[name] = np.ndarray(shape, dtype, raw, offset)
            else:
                batch[name] = _tensor_view(buffer, offset, dtype, shape)
    return batches


def _tensor_view(
    buffer: torch.Tensor, offset: int, dtype: np.dtype, shape: tuple[int, ...]
) -> torch.Tensor:
    nbytes = math.prod(shape) * dtype.itemsize
    return buffer[offset : offset + nbytes].view(_torch_dtype(dtype)).view(shape)


def _run(places: Sequence[ArraySlot | None]) -> tuple[int, np.dtype, list[int], tuple] | None:
    """(offset, dtype, rows per batch, row shape) when ``places`` are one numeric run."""
    if not places or any(place is None for place in places):
        return None
    first_offset, dtype_str, first_shape = places[0]  # type: ignore[misc]
    dtype = _numpy_dtype(dtype_str)
    if dtype.kind in "USO" or not first_shape:
        return None
    row_shape, rows, expected = first_shape[1:], [], first_offset
    for offset, other_dtype, shape in places:  # type: ignore[misc]
        if other_dtype != dtype_str or not shape or shape[1:] != row_shape or offset != expected:
            return None
        rows.append(shape[0])
        expected += math.prod(shape) * dtype.itemsize
    return first_offset, dtype, rows, row_shape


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
        copy = (
            torch.empty(nbytes, dtype=torch.uint8, pin_memory=True)
            if pinned
            else _copy_buffer(nbytes)
        )
        source = channel.arena[worker][slot] if pool == ARENA else channel.received[pool, slot]
        # numpy's copy runs on this thread; torch's would start intra-op threads, which
        # spin against the workers on a machine with few cores (5 ms instead of 0.1 ms).
        np.copyto(copy.numpy(), source.numpy()[:nbytes])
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
        yield from batch_views(buffer, self.layouts)


def _keep_descriptors_from_children() -> None:
    """Mark this process's file descriptors (but stdio) not inherited by programs it starts.

    Sharing by name starts ``torch_shm_manager`` from this worker. A worker started by
    ``spawn`` or ``forkserver`` holds the write end of its exit sentinel as an inheritable
    descriptor (multiprocessing passes it so), and a manager holding it too kept the
    loader from seeing the worker exit: 5 s per worker at every shutdown.
    """
    for name in os.listdir("/proc/self/fd") if os.path.isdir("/proc/self/fd") else ():
        descriptor = int(name)
        if descriptor > 2:
            with contextlib.suppress(OSError):
                os.set_inheritable(descriptor, False)


class _WorkerPool:
    """A worker's shared-memory buffers and which of them the trainer has handed back.

    ``arena``: buffers the trainer's process maps already (made before the fork); they
    are used first and never replaced. Named buffers are made when none is free.
    """

    def __init__(self, returns: Connection, arena: Sequence[torch.Tensor] = ()) -> None:
        self.token = secrets.token_hex(8)
        self.returns = returns
        self.arena = list(arena)
        self.arena_free = [True] * len(self.arena)
        self.buffers: list[torch.Tensor] = []
        self.free: list[bool] = []

    def new_epoch(self) -> None:
        """Every slot free: what an abandoned epoch left in flight is never read."""
        self._collect()
        self.arena_free = [True] * len(self.arena)
        self.free = [True] * len(self.buffers)

    def _collect(self) -> None:
        while self.returns.poll():
            pool, slot = self.returns.recv_bytes().decode().split(":")
            if pool == ARENA:
                self.arena_free[int(slot)] = True
            elif pool == self.token:
                self.free[int(slot)] = True

    def acquire(self, nbytes: int) -> tuple[str, int, torch.Tensor, bool]:
        """A free slot of at least ``nbytes``: (pool name, slot, buffer, buffer is new)."""
        self._collect()
        for slot, buffer in enumerate(self.arena):
            if self.arena_free[slot] and buffer.numel() >= nbytes:
                self.arena_free[slot] = False
                return ARENA, slot, buffer, False
        for slot, buffer in enumerate(self.buffers):
            if self.free[slot] and buffer.numel() >= nbytes:
                self.free[slot] = False
                return self.token, slot, buffer, False
        # By name, not by file descriptor: a descriptor costs a socket round trip per
        # message. Only this worker process sends tensors.
        _keep_descriptors_from_children()  # before torch starts its shm manager
        torch.multiprocessing.set_sharing_strategy("file_system")
        storage = torch.UntypedStorage._new_shared(nbytes + nbytes // 4)  # room to vary
        buffer = torch.empty(0, dtype=torch.uint8).set_(storage)
        replace = next((s for s, free in enumerate(self.free) if free), None)
        if replace is None:
            self.buffers.append(buffer)
            self.free.append(False)
            return self.token, len(self.buffers) - 1, buffer, True
        self.buffers[replace], self.free[replace] = buffer, False
        return self.token, replace, buffer, True


class TransferChannel:
    """The slot pools of one loader's workers and the pipes that hand slots back.

    Made in the trainer's process before the workers start; each worker uses its copy
    (``pack`` in the worker), the trainer's process ``received`` and ``release``.
    ``arena_slots`` regions of ``arena_bytes`` per worker are made here, for workers
    that ``fork`` inherits them (a spawned worker's copy has none and names its slots).
    """

    def __init__(self, num_workers: int, arena_slots: int = 0, arena_bytes: int = 0) -> None:
        self.token = secrets.token_hex(8)
        pipes = [multiprocessing.Pipe(duplex=False) for _ in range(num_workers)]
        self._returns = [receiver for receiver, _ in pipes]
        self._senders = [sender for _, sender in pipes]
        self.received: dict[tuple[str, int], torch.Tensor] = {}
        self._regions = [
            [_shared_region(arena_bytes) for _ in range(arena_slots if arena_bytes else 0)]
            for _ in range(num_workers)
        ]
        self.arena = [
            [torch.frombuffer(region, dtype=torch.uint8) for region in regions]
            for regions in self._regions
        ]
        self._pool: _WorkerPool | None = None
        _CHANNELS[self.token] = self

    def __getstate__(self) -> dict[str, Any]:
        empty = [[] for _ in self.arena]  # mappings do not travel: a spawned worker names
        return {**self.__dict__, "received": {}, "_pool": None, "_regions": empty, "arena": empty}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def start_epoch(self, worker: int) -> None:
        """Called by worker ``worker`` as its epoch begins."""
        if self._pool is None:
            self._pool = _WorkerPool(self._returns[worker], self.arena[worker])
        self._pool.new_epoch()

    def pack(self, worker: int, batches: Sequence[Mapping[str, Any]]) -> PackedBatches:
        """``batches`` in a pooled slot of worker ``worker`` (in the worker process)."""
        if self._pool is None:
            self.start_epoch(worker)
        assert self._pool is not None
        layouts, nbytes = plan(batches)
        pool, slot, buffer, new = self._pool.acquire(nbytes)
        fill(buffer, batches, layouts)
        key = (self.token, pool, worker, slot, nbytes)
        return PackedBatches(buffer if new else None, layouts, key)

    def release(self, worker: int, pool: str, slot: int) -> None:
        """Hand a slot back to its worker (in the trainer's process)."""
        self._senders[worker].send_bytes(f"{pool}:{slot}".encode())

    def recycle(self) -> None:
        """Keep this channel's arena for the next channel (its workers are done with it).

        Only after an iteration that every worker finished: a worker of an abandoned
        one may still be filling a slot, so that channel's regions are dropped instead.
        """
        self.arena = [[] for _ in self.arena]
        kept = sum(len(region) for region in _SPARE_REGIONS)
        for region in (region for regions in self._regions for region in regions):
            if kept + len(region) <= _SPARE_BYTES:
                _SPARE_REGIONS.append(region)
                kept += len(region)
        self._regions = [[] for _ in self._regions]
