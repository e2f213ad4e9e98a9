"""The sample order of one epoch and its partition over ranks and workers (numpy only).

**Order.** An epoch over experiences e_1 ... e_n (in stream order) with ``n_k`` samples
each is the sequence of *positions* 0 .. T-1, T = sum n_k: first all of e_1, then all
of e_2, ... Within experience ``e`` the samples are permuted by a generator seeded with
``(seed, epoch, e)``, so an experience's order does not depend on which other
experiences are selected. The IID view permutes all T positions at once with
``(seed, epoch, IID_KEY)``, mixing experiences (seed 000's IID-Offline upper bound).

**Partition.** The positions are cut into blocks of ``block_size`` (the batch size).
Global block ``b`` belongs to rank ``b mod world_size``; a rank's blocks, in order,
form its local sequence, which is cut again into blocks from the resume point on, and
dealt to the workers in turns of consecutive blocks: turn ``t`` belongs to worker
``t mod num_workers`` and holds ``min(blocks_per_turn, 2 ** (t // num_workers))``
blocks (the ramp lets an epoch's first batches arrive after one block's work, not a
whole turn's). So every position belongs to exactly one (rank, worker); ranks get
equally many blocks (±1, or exactly with ``drop_last``); a rank's local sequence keeps
experience order; and a DataLoader, which takes one item (a turn's batches) from each
worker in turn, yields a rank's blocks in exactly their local order, whatever ``num_workers``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

# Third seed word of the IID view's permutation; experience indices never reach it.
IID_KEY = 2**31 - 1


def experience_permutation(seed: int, epoch: int, experience: int, size: int) -> np.ndarray:
    """The (seed, epoch) order of one experience's ``size`` samples."""
    return np.random.default_rng([seed, epoch, experience]).permutation(size)


@dataclass(frozen=True)
class Partition:
    """Who reads which positions: one (rank, worker) out of world_size x num_workers."""

    total: int
    block_size: int
    rank: int = 0
    world_size: int = 1
    worker: int = 0
    num_workers: int = 1
    drop_last: bool = False
    blocks_per_turn: int = 1

    def __post_init__(self) -> None:
        if self.block_size < 1:
            raise ValueError(f"block size must be >= 1, got {self.block_size}")
        if self.blocks_per_turn < 1:
            raise ValueError(f"blocks per turn must be >= 1, got {self.blocks_per_turn}")
        if not 0 <= self.rank < self.world_size:
            raise ValueError(f"rank {self.rank} outside world size {self.world_size}")
        if not 0 <= self.worker < self.num_workers:
            raise ValueError(f"worker {self.worker} outside {self.num_workers} workers")

    @property
    def num_blocks(self) -> int:
        """Global blocks of the epoch: the last may be short, or with ``drop_last`` only
        whole blocks, as many for every rank (DistributedSampler's rule), since a DDP rank
        with one batch less leaves the others waiting at their gradient all-reduce."""
        whole, rest = divmod(self.total, self.block_size)
        if self.drop_last:
            return whole - whole % self.world_size
        return whole + (1 if rest else 0)

    @property
    def rank_length(self) -> int:
        """Positions in this rank's local sequence."""
        blocks = range(self.rank, self.num_blocks, self.world_size)
        if not blocks:
            return 0
        last = blocks[-1]
        last_size = min(self.block_size, self.total - last * self.block_size)
        return (len(blocks) - 1) * self.block_size + last_size

    def global_position(self, local: int) -> int:
        """The epoch position of this rank's local position ``local``."""
        block, within = divmod(local, self.block_size)
        return (self.rank + block * self.world_size) * self.block_size + within

    def chunks(self, skip: int = 0) -> Iterator[list[tuple[int, int]]]:
        """This worker's blocks of the rank's sequence after ``skip`` local positions.

        Each block is a list of global ``[start, stop)`` ranges (two when a resume point
        splits a global block), in local order.
        """
        for turn in self.turns(skip):
            yield from turn

    def turns(self, skip: int = 0) -> Iterator[list[list[tuple[int, int]]]]:
        """This worker's turns after ``skip``: lists of blocks (see the module doc)."""
        length = self.rank_length
        if not 0 <= skip <= length:
            raise ValueError(f"cannot skip {skip} of this rank's {length} samples")
        turn_start, turn = skip, 0
        while turn_start < length:
            blocks = min(self.blocks_per_turn, 2 ** (turn // self.num_workers))
            turn_stop = min(turn_start + blocks * self.block_size, length)
            if turn % self.num_workers == self.worker:
                yield [
                    self._ranges(start, min(start + self.block_size, turn_stop))
                    for start in range(turn_start, turn_stop, self.block_size)
                ]
            turn_start, turn = turn_stop, turn + 1

    def _ranges(self, local_start: int, local_stop: int) -> list[tuple[int, int]]:
        ranges = []
        local = local_start
        while local < local_stop:
            block_end = (local // self.block_size + 1) * self.block_size
            stop = min(block_end, local_stop)
            begin = self.global_position(local)
            ranges.append((begin, begin + stop - local))
            local = stop
        return ranges


@dataclass(frozen=True)
class Segment:
    """Positions of one experience inside a range.

    ``positions`` is the stretch as positions in the experience's epoch order;
    ``rows`` (computed on use) are the same samples as indices of its selected samples,
    so ``experience_samples[order.permutation(slot)][positions]`` is
    ``experience_samples[rows]``. A gather that permuted the experience once needs only
    ``positions``.
    """

    slot: int  # position of the experience in the selection (0 = first selected)
    positions: slice
    order: EpochOrder = field(repr=False, compare=False)

    def __len__(self) -> int:
        return self.positions.stop - self.positions.start

    @property
    def rows(self) -> np.ndarray:
        return self.order.rows(self.slot, self.positions)


class EpochOrder:
    """Map epoch positions to (experience slot, sample row), for one (seed, epoch)."""

    def __init__(
        self,
        experience_indices: Sequence[int],
        counts: Sequence[int],
        seed: int,
        epoch: int,
        shuffle: bool = True,
        iid: bool = False,
    ) -> None:
        if len(experience_indices) != len(counts):
            raise ValueError("one sample count per experience expected")
        self.experience_indices = np.asarray(experience_indices, dtype=np.int64)
        self.counts = np.asarray(counts, dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(self.counts)])
        self.seed, self.epoch, self.shuffle, self.iid = seed, epoch, shuffle, iid
        self._cached: tuple[int, np.ndarray] | None = None
        self._global: np.ndarray | None = None

    @property
    def total(self) -> int:
        return int(self.offsets[-1])

    def _permutation(self, slot: int) -> np.ndarray:
        if self._cached is None or self._cached[0] != slot:
            size = int(self.counts[slot])
            index = int(self.experience_indices[slot])
            self._cached = (slot, experience_permutation(self.seed, self.epoch, index, size))
        return self._cached[1]

    def permutation(self, slot: int) -> np.ndarray | None:
        """The epoch order of experience ``slot``'s samples; None when not shuffled.

        Computed afresh (no cache), so a read-ahead thread may call it.
        """
        if not self.shuffle:
            return None
        size, index = int(self.counts[slot]), int(self.experience_indices[slot])
        return experience_permutation(self.seed, self.epoch, index, size)

    def rows(self, slot: int, positions: slice) -> np.ndarray:
        """Indices of experience ``slot``'s samples at ``positions`` of its epoch order."""
        if not self.shuffle:
            return np.arange(positions.start, positions.stop)
        return self._permutation(slot)[positions]

    def iid_positions(self, start: int, stop: int) -> np.ndarray:
        """IID view: the concatenated-sample indices at positions ``[start, stop)``."""
        if self._global is None:
            rng = np.random.default_rng([self.seed, self.epoch, IID_KEY])
            self._global = rng.permutation(self.total) if self.shuffle else np.arange(self.total)
        return self._global[start:stop]

    def _first_slot(self, position: int) -> int:
        """The experience slot holding ``position`` (skips experiences without samples)."""
        return int(np.searchsorted(self.offsets, position, side="right")) - 1

    def slots_needed(self, chunks: Sequence[Sequence[tuple[int, int]]]) -> list[int]:
        """Ordered view: the experience slots these chunks touch, in order of first need."""
        slots: list[int] = []
        for ranges in chunks:
            for start, stop in ranges:
                for slot in range(self._first_slot(start), self._first_slot(stop - 1) + 1):
                    if self.counts[slot] and (not slots or slots[-1] != slot):
                        slots.append(slot)
        return slots

    def segments(self, start: int, stop: int) -> list[Segment]:
        """Ordered view: the experience segments of positions ``[start, stop)``, in order."""
        if self.iid:
            raise ValueError("the IID view has no experience segments; use iid_positions")
        segments = []
        slot = self._first_slot(start)
        while start < stop:
            end = min(stop, int(self.offsets[slot + 1]))
            if end > start:
                within = slice(start - int(self.offsets[slot]), end - int(self.offsets[slot]))
                segments.append(Segment(slot, within, self))
            start = end
            slot += 1
        return segments
