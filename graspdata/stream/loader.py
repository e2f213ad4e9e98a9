"""``StreamLoader``: a DataLoader over an ``ExperienceStream`` that can resume mid-epoch.

With ``num_workers > 0`` the stream is iterated by copies in the worker processes, so
only the consumer knows how far the epoch got. The loader counts the samples of every
batch it hands out and saves that count with the stream's configuration (the
approach of mosaicml-streaming's ``StreamingDataLoader``). It picks the DataLoader
arguments that keep the stream's guarantees: ``batch_size=None`` for a batched
stream; ``batch_size=loader_batch_size`` and ``collate_grasps`` for a per-sample one.
Workers send batches as numpy arrays, which travel inside the message, and the loader
makes them tensors here: cheaper than a shared-memory segment per tensor for batches
of tens of kB. With ``persistent_workers=True`` the workers outlive the epoch: the
stream then keeps its epoch and resume point in shared memory (``share_progress``), so
``set_epoch`` and ``load_state_dict`` reach the workers' copies, and each epoch is
exact-once and resumable as without them.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import torch
from torch.utils.data import DataLoader

from graspdata.stream.batches import batch_to_torch
from graspdata.stream.collate import collate_grasps, collate_grasps_to_numpy
from graspdata.stream.stream import ExperienceStream


class StreamLoader(DataLoader):
    """``DataLoader(stream, ...)`` with ``state_dict``/``load_state_dict``."""

    def __init__(self, stream: ExperienceStream, num_workers: int = 0, **kwargs: Any) -> None:
        if kwargs.get("persistent_workers") and num_workers > 0:
            stream.share_progress()  # before the workers copy the stream
        for fixed in ("batch_size", "shuffle", "sampler", "batch_sampler", "collate_fn"):
            if fixed in kwargs:
                raise ValueError(f"{fixed} is set by the stream, not the loader")
        in_workers = num_workers > 0
        if stream.batch_size is None:
            batch_size: int | None = stream.block_size
            collate = collate_grasps_to_numpy if in_workers else collate_grasps
        else:
            batch_size, collate = None, _unchanged
        super().__init__(
            stream, batch_size=batch_size, num_workers=num_workers, collate_fn=collate, **kwargs
        )
        self.stream = stream
        self.samples_consumed = 0

    def __iter__(self) -> Iterator[Any]:
        self.samples_consumed = self.stream.start_position
        self.stream._numpy_batches = self.num_workers > 0
        try:
            batches = super().__iter__()  # starts the workers with a copy of the stream
        finally:
            self.stream._numpy_batches = False
        for batch in batches:
            batch = batch_to_torch(batch)
            if self.pin_memory:
                batch = {k: v.pin_memory() if torch.is_tensor(v) else v for k, v in batch.items()}
            self.samples_consumed += len(batch["experience"])
            yield batch

    def state_dict(self) -> dict[str, Any]:
        """The stream's state with the samples this loader has handed out this epoch."""
        return self.stream.state_dict(samples_consumed=self.samples_consumed)

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue after the saved samples on the next iteration."""
        self.stream.load_state_dict(state)
        self.samples_consumed = self.stream.start_position


def _unchanged(batch: Any) -> Any:
    """The batched stream's batches are complete: no collation (picklable for workers)."""
    return batch
