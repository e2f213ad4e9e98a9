"""An epoch number that ``set_epoch`` hands to a DataLoader's persistent workers.

Persistent workers keep the dataset copy they were started with, so a plain attribute
set in the trainer's process never reaches them: each epoch would repeat the first one's
augmentation. The number lives in shared memory instead (``share_memory_``), which the
worker copies share with the trainer's, under fork, spawn and forkserver alike.
"""

from __future__ import annotations

import torch


class SharedEpoch:
    """An epoch number (>= 0) readable by every copy of the dataset that holds it."""

    def __init__(self, epoch: int = 0) -> None:
        self._value = torch.zeros(1, dtype=torch.int64).share_memory_()
        self.set(epoch)

    def get(self) -> int:
        return int(self._value[0])

    def set(self, epoch: int) -> None:
        if epoch < 0:
            raise ValueError(f"epoch must be >= 0, got {epoch}")
        self._value[0] = epoch


class SharedEpochDataset:
    """A base for datasets whose augmentation draws from ``self._epoch``, a ``SharedEpoch``."""

    _epoch: SharedEpoch

    @property
    def epoch(self) -> int:
        """The epoch whose augmentation items draw (shared with persistent workers)."""
        return self._epoch.get()

    def set_epoch(self, epoch: int) -> None:
        """Draw the augmentation of epoch ``epoch`` from now on, in persistent DataLoader
        workers too."""
        self._epoch.set(epoch)
