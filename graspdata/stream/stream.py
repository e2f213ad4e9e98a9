"""``ExperienceStream``: a release as an ordered stream of experiences for torch trainers.

An epoch yields every selected sample of e_1, then of e_2, ... (``graspdata.stream.order``
for the exact rule): shuffled within each experience by (seed, epoch), or across all of
them in the IID view. The epoch is cut into blocks of the batch size, dealt to
distributed ranks and then to DataLoader workers, so each sample is yielded exactly
once per epoch by exactly one (rank, worker), and a rank's DataLoader yields its
samples in experience order whatever ``num_workers`` is.

Two modes give the same samples in the same order:

- **batched** (``batch_size=B``): ready batches (``graspdata.stream.batches`` layout),
  gathered with array operations; use ``DataLoader(stream, batch_size=None)``;
- **per sample** (no ``batch_size``): sample dicts; use ``DataLoader(stream,
  batch_size=B, collate_fn=collate_grasps)`` and pass the same ``B`` as
  ``loader_batch_size`` so that blocks and the loader's batches coincide.

Resuming: ``state_dict()`` records the configuration and how many of this rank's
samples were consumed; ``load_state_dict`` on a fresh stream continues right after
them. Iterated in this process the stream counts by itself; with DataLoader workers
(which iterate copies) use ``StreamLoader``, which counts what the trainer received.

Memory: the ordered stream holds, per worker, the experience being gathered, the next
one (read ahead in a background thread) and a window of clouds; the IID view holds all
selected experiences' arrays, since any batch may need any.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import torch
from torch.utils.data import IterableDataset, get_worker_info

from graspdata.release.layout import SPLITS
from graspdata.release.reader import Release
from graspdata.stream.batches import (
    CLOUD_MODES,
    CloudMode,
    ExperienceReader,
    batch_to_torch,
    make_batch,
    split_batch,
)
from graspdata.stream.gather import IIDGather, OrderedGather
from graspdata.stream.order import EpochOrder, Partition
from graspdata.stream.release import open_release
from graspdata.stream.transfer import PackedBatches, TransferChannel
from graspdata.transforms import Augmentation

STATE_FORMAT = "graspdata.stream/1"
# Third seed word of the augmentation generators (first two: seed, epoch).
AUGMENTATION_KEY = 0xA06
# State keys that must match for a state to be loaded (epoch and progress may differ).
_CONFIG_KEYS = (
    "release",
    "split",
    "experiences",
    "iid",
    "shuffle",
    "seed",
    "only_successful",
    "block_size",
    "drop_last",
    "rank",
    "world_size",
    "clouds",
    "augmentation",
)
# Keys added after states were first saved: a state without them still loads.
_ADDED_CONFIG_KEYS = frozenset({"clouds", "augmentation"})


def _distributed_rank() -> tuple[int, int]:
    if torch.distributed.is_available() and torch.distributed.is_initialized():
        return torch.distributed.get_rank(), torch.distributed.get_world_size()
    return 0, 1


def _share_decode_threads(num_workers: int) -> None:
    """Give a worker its share of the cores for Parquet decoding.

    pyarrow decodes with a pool of one thread per core in every process: with W workers
    that is W pools on the same cores, which made 2 workers on 2 cores 10-15 % slower.
    """
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    pa.set_cpu_count(max(1, (cores or 1) // num_workers))


class ExperienceStream(IterableDataset):
    """An epoch of one split of a release, experience by experience (see module doc).

    ``experiences`` selects stream indices (e.g. ``range(K)`` or ``[i]`` to train one
    experience at a time); they are read in stream order. ``clouds`` chooses whether a
    batch carries each experience's cloud once (``"per_batch"``) or one per sample.
    ``augmentation`` (``graspdata.transforms.Augmentation``) transforms every batch,
    seeded by (seed, epoch, first position of the batch). ``rank``/``world_size``
    default to ``torch.distributed``'s when it is initialised, else 0 and 1.
    """

    def __init__(
        self,
        release: Release | str | Path,
        split: str = "train",
        shuffle: bool = True,
        seed: int = 0,
        epoch: int = 0,
        only_successful: bool = True,
        *,
        experiences: Sequence[int] | None = None,
        iid: bool = False,
        batch_size: int | None = None,
        loader_batch_size: int = 1,
        drop_last: bool = False,
        clouds: CloudMode = "per_batch",
        augmentation: Augmentation | None = None,
        rank: int | None = None,
        world_size: int | None = None,
    ) -> None:
        super().__init__()
        self.release = release if isinstance(release, Release) else open_release(release)
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        if clouds not in CLOUD_MODES:
            raise ValueError(f"clouds must be one of {CLOUD_MODES}, got {clouds!r}")
        if batch_size is not None and loader_batch_size != 1:
            raise ValueError("give batch_size (batched mode) or loader_batch_size, not both")
        if seed < 0 or epoch < 0:
            raise ValueError(f"seed and epoch must be >= 0, got {seed}, {epoch}")
        available = self.release.experiences()
        selected = range(len(available)) if experiences is None else sorted(set(experiences))
        if any(not 0 <= index < len(available) for index in selected):
            raise ValueError(f"experience indices must lie in 0..{len(available) - 1}")
        default_rank, default_world = _distributed_rank()
        self.rank = default_rank if rank is None else rank
        self.world_size = default_world if world_size is None else world_size
        self.split = split
        self.shuffle = shuffle
        self.seed = seed
        self.only_successful = only_successful
        self.iid = iid
        self.batch_size = batch_size
        self.block_size = batch_size if batch_size is not None else loader_batch_size
        self.drop_last = drop_last
        self.clouds: CloudMode = clouds
        self.augmentation = augmentation
        self.experiences = tuple(available[index] for index in selected)
        self.counts = tuple(e.num_grasps(split, only_successful) for e in self.experiences)
        self.epoch = epoch
        self._skip = 0
        self._consumed = 0
        self._changes = 0  # set_epoch / load_state_dict calls, so a loader sees one mid-way
        # Set by StreamLoader while it starts workers (batched mode): each worker sends
        # this many consecutive batches at a time, in a slot of the channel's pool.
        self._batches_per_transfer = 0
        self._transfer: TransferChannel | None = None
        # Epoch and resume point in shared memory once a loader keeps its workers
        # (``share_progress``): a persistent worker's copy reads them at each new epoch.
        self._progress: torch.Tensor | None = None
        self.partition(0, 1)  # validates block size, rank and world size now

    # -- sizes ---------------------------------------------------------------------

    @property
    def total_samples(self) -> int:
        """Selected samples in one epoch, over all ranks."""
        return int(sum(self.counts))

    def partition(self, worker: int, num_workers: int, blocks_per_turn: int = 1) -> Partition:
        """How this rank's share is dealt to ``num_workers`` workers."""
        return Partition(
            self.total_samples,
            self.block_size,
            self.rank,
            self.world_size,
            worker,
            num_workers,
            self.drop_last,
            blocks_per_turn,
        )

    @property
    def num_samples(self) -> int:
        """Samples this rank yields in the current epoch from the resume point on."""
        return self.partition(0, 1).rank_length - self._skip

    @property
    def start_position(self) -> int:
        """Samples of this rank's epoch that the next iteration skips (the resume point)."""
        return self._skip

    def __len__(self) -> int:
        """Items this rank yields: batches in batched mode, else samples."""
        if self.batch_size is None:
            return self.num_samples
        return -(-self.num_samples // self.batch_size)

    # -- epochs and resume -----------------------------------------------------------

    def set_epoch(self, epoch: int) -> None:
        """Start epoch ``epoch`` from its beginning (new (seed, epoch) order)."""
        if epoch < 0:
            raise ValueError(f"epoch must be >= 0, got {epoch}")
        self.epoch = epoch
        self._skip = 0
        self._consumed = 0
        self._changes += 1

    def share_progress(self) -> None:
        """Keep the epoch and resume point in shared memory, for persistent workers.

        Their copies of the stream live across epochs. ``publish_progress`` writes the
        epoch and resume point there when an iteration starts (``StreamLoader`` does),
        and every worker reads them when its part of that iteration begins; a
        ``set_epoch`` or ``load_state_dict`` during an iteration is for the next one, as
        a sampler's ``set_epoch`` is. Call before the workers start.
        """
        if self._progress is None:
            self._progress = torch.zeros(2, dtype=torch.int64).share_memory_()
        self.publish_progress()

    def publish_progress(self) -> None:
        """Hand the epoch and resume point to persistent workers, for the iteration that
        starts now (no-op without ``share_progress``)."""
        progress = getattr(self, "_progress", None)
        if progress is not None:
            progress[0], progress[1] = self.epoch, self._skip

    def state_dict(self, samples_consumed: int | None = None) -> dict[str, Any]:
        """Where this rank stands: configuration, epoch and samples consumed so far.

        ``samples_consumed`` defaults to what this process's iteration has handed out;
        with DataLoader workers pass what the trainer received (``StreamLoader`` does).
        """
        consumed = self._consumed if samples_consumed is None else samples_consumed
        if not self._skip <= consumed <= self.partition(0, 1).rank_length:
            raise ValueError(f"{consumed} samples consumed is outside this rank's epoch")
        return {
            "format": STATE_FORMAT,
            "release": self.release.content_sha256,
            "split": self.split,
            "experiences": [e.index for e in self.experiences],
            "iid": self.iid,
            "shuffle": self.shuffle,
            "seed": self.seed,
            "only_successful": self.only_successful,
            "block_size": self.block_size,
            "drop_last": self.drop_last,
            "rank": self.rank,
            "world_size": self.world_size,
            "clouds": self.clouds,
            "augmentation": None if self.augmentation is None else asdict(self.augmentation),
            "epoch": self.epoch,
            "samples_consumed": consumed,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Continue from ``state``; the stream must be configured as when it was saved."""
        if state.get("format") != STATE_FORMAT:
            raise ValueError(f"not a stream state of format {STATE_FORMAT}: {state.get('format')}")
        current = self.state_dict(samples_consumed=self._skip)
        missing = [k for k in (*_CONFIG_KEYS, "epoch", "samples_consumed") if k not in state]
        missing = [k for k in missing if k not in _ADDED_CONFIG_KEYS]
        if missing:
            raise ValueError(f"stream state lacks {', '.join(missing)}: not a saved stream state")
        differing = [k for k in _CONFIG_KEYS if k in state and state[k] != current[k]]
        if differing:
            shown = ", ".join(f"{k}: saved {state[k]!r}, now {current[k]!r}" for k in differing)
            raise ValueError(f"stream state does not match this stream ({shown})")
        self.set_epoch(int(state["epoch"]))
        length = self.partition(0, 1).rank_length
        consumed = int(state["samples_consumed"])
        if not 0 <= consumed <= length:
            raise ValueError(f"saved progress {consumed} outside this rank's {length} samples")
        self._skip = self._consumed = consumed

    # -- iteration -------------------------------------------------------------------

    def __iter__(self) -> Iterator[Any]:
        info = get_worker_info()
        worker, num_workers = (0, 1) if info is None else (info.id, info.num_workers)
        if info is not None and self._progress is not None:  # a persistent worker's copy
            self.epoch, self._skip = int(self._progress[0]), int(self._progress[1])
        if info is not None:
            _share_decode_threads(num_workers)
        self._consumed = self._skip
        changes = self._changes
        if info is not None and self._transfer is not None and self.batch_size is not None:
            self._transfer.start_epoch(worker)
            yield from self._packed(
                self.partition(worker, num_workers, self._batches_per_transfer),
                self._transfer,
            )
            return
        for arrays in self._batches(list(self.partition(worker, num_workers).chunks(self._skip))):
            if self.batch_size is not None:
                self._consumed += len(arrays["experience"])
                yield batch_to_torch(arrays)
                continue
            for sample in split_batch(batch_to_torch(arrays)):
                self._consumed += 1
                yield sample
        if info is None and self._changes == changes:  # no set_epoch etc. meanwhile
            self.resume_done()

    def resume_done(self) -> None:
        """An iteration ran to its end: a resume point served that one iteration, and the
        next starts the epoch from its beginning (``state_dict`` still says how far this
        one got)."""
        self._skip = 0

    def _packed(self, partition: Partition, channel: TransferChannel) -> Iterator[PackedBatches]:
        """This worker's turns, each turn's batches packed in a slot for one transfer."""
        turns = list(partition.turns(self._skip))
        batches = self._batches([block for turn in turns for block in turn])
        try:
            for turn in turns:
                packed = [next(batches) for _ in turn]
                self._consumed += sum(len(arrays["experience"]) for arrays in packed)
                yield channel.pack(partition.worker, packed)
        finally:
            batches.close()

    def _order(self) -> EpochOrder:
        indices = [e.index for e in self.experiences]
        return EpochOrder(indices, self.counts, self.seed, self.epoch, self.shuffle, self.iid)

    def _rng(self, epoch: int, first_position: int) -> np.random.Generator | None:
        if self.augmentation is None:
            return None
        return np.random.default_rng([self.seed, epoch, AUGMENTATION_KEY, first_position])

    def _batches(self, chunks: list[list[tuple[int, int]]]) -> Iterator[dict[str, Any]]:
        """The batches of these blocks (this worker's, in order) as numpy arrays."""
        if not chunks:
            return
        order = self._order()  # this iteration's epoch: a set_epoch now is for the next
        reader = ExperienceReader(self.release, self.split, self.only_successful)
        if self.iid:
            gather: IIDGather | OrderedGather = IIDGather(reader, self.experiences, self.counts)
        else:
            gather = OrderedGather(reader, self.experiences, order, order.slots_needed(chunks))
        object_ids = {e.index: e.object_id for e in self.experiences}
        try:
            for ranges in chunks:
                arrays, experience, clouds = gather(order, ranges)
                yield make_batch(
                    arrays,
                    experience,
                    clouds,
                    object_ids,
                    self.clouds,
                    self.augmentation,
                    self._rng(order.epoch, ranges[0][0]),
                )
        finally:
            gather.close()
