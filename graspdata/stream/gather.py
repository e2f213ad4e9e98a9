"""Gather a block's rows from loaded experiences: ordered (with read-ahead) or IID.

``OrderedGather`` walks one worker's blocks, whose positions only move forward, so it
holds the experiences being gathered and reads the next ones this worker needs in a
background thread, a group of consecutive experiences per Parquet call, ``READ_AHEAD``
groups ahead: Parquet decoding and Zarr reads release the GIL, so those reads overlap
gathering and training on the current one. The thread also puts each experience's
samples in epoch order. At most ``1 + READ_AHEAD`` groups (each at most
``GROUP_EXPERIENCES`` experiences and ``GROUP_ROWS`` samples) are in memory per
worker, whatever the release size.

``IIDGather`` (the IID view) needs any row at any time and holds every selected
experience.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from graspdata.stream.batches import ExperienceReader, LoadedExperience
from graspdata.stream.columns import GraspArrays
from graspdata.stream.order import EpochOrder
from graspdata.stream.release import Experience

Gathered = tuple[GraspArrays, np.ndarray, dict[int, np.ndarray]]

# Reads queued ahead of the experience being gathered; each read is a group of up to
# GROUP_EXPERIENCES consecutive experiences and GROUP_ROWS samples (one Parquet call,
# which pyarrow decodes in parallel: ~25 % faster than a call per experience here).
READ_AHEAD = 2
GROUP_EXPERIENCES = 8
GROUP_ROWS = 65_536
# The first read of an epoch: what the first batch waits for.
FIRST_GROUP_EXPERIENCES = 1


class OrderedGather:
    """Rows of a block, experience by experience, with one experience of read-ahead."""

    def __init__(
        self,
        reader: ExperienceReader,
        experiences: Sequence[Experience],
        order: EpochOrder,
        slots_needed: Sequence[int],
    ) -> None:
        self.reader = reader
        self.experiences = experiences
        self.order = order
        self.slots_needed = list(slots_needed)
        self._executor = ThreadPoolExecutor(1, thread_name_prefix="graspdata-read-ahead")
        self._pending: dict[int, tuple[Future[list[LoadedExperience]], int]] = {}
        self._current_group: Future[list[LoadedExperience]] | None = None
        self._next_need = 0
        self._current: LoadedExperience | None = None
        self._current_slot = -1
        self._read_ahead()

    def _next_group(self) -> list[int]:
        """The next slots to read together: consecutive needs, up to the group limits.

        The first group is the first experience alone, so that the first batch waits
        for one experience's read, not eight.
        """
        group: list[int] = []
        rows = 0
        limit = FIRST_GROUP_EXPERIENCES if self._next_need == 0 else GROUP_EXPERIENCES
        while self._next_need < len(self.slots_needed) and len(group) < limit:
            slot = self.slots_needed[self._next_need]
            size = self.experiences[slot].num_grasps(self.reader.split, self.reader.only_successful)
            if group and rows + size > GROUP_ROWS:
                break
            group.append(slot)
            rows += size
            self._next_need += 1
        return group

    def _read_ahead(self) -> None:
        """Queue reads until ``READ_AHEAD`` groups wait whole, besides the one being gathered.

        Counted by what is not consumed yet, not by what is still reading: a trainer
        slower than the reads must not let finished groups pile up.
        """
        while True:
            waiting = {id(future) for future, _ in self._pending.values()}
            started = self._current_group is not None and id(self._current_group) in waiting
            if len(waiting) - started >= READ_AHEAD:
                return
            group = self._next_group()
            if not group:
                return
            future = self._executor.submit(self._read, group)
            for position, slot in enumerate(group):
                self._pending[slot] = (future, position)

    def _read(self, slots: list[int]) -> list[LoadedExperience]:
        """Read experiences ``slots`` and put each one's samples in epoch order.

        Runs in the read-ahead thread. Batches are then contiguous stretches: views, not
        per-batch gathers.
        """
        loaded = self.reader.load_many([self.experiences[slot] for slot in slots])
        out = []
        for slot, experience in zip(slots, loaded, strict=True):
            permutation = self.order.permutation(slot)
            if permutation is not None:
                experience = replace(experience, arrays=experience.arrays.take(permutation))
            out.append(experience)
        return out

    def _load(self, slot: int) -> LoadedExperience:
        if slot != self._current_slot:
            self._current = None  # done with it: positions only move forward
            pending = self._pending.pop(slot, None)
            if pending is None:
                raise RuntimeError(f"experience slot {slot} was not among the slots needed")
            future, position = pending
            self._current, self._current_slot = future.result()[position], slot
            self._current_group = future
            self._read_ahead()
        assert self._current is not None
        return self._current

    def __call__(self, order: EpochOrder, ranges: list[tuple[int, int]]) -> Gathered:
        if order is not self.order:
            raise ValueError("an OrderedGather serves the epoch order it was made for")
        parts, experience, clouds = [], [], {}
        for start, stop in ranges:
            for segment in order.segments(start, stop):
                loaded = self._load(segment.slot)
                index = loaded.experience.index
                clouds[index] = loaded.points
                parts.append(loaded.arrays.take(segment.positions))
                experience.append(np.full(len(segment), index, dtype=np.int64))
        return GraspArrays.concatenate(parts), np.concatenate(experience), clouds

    def close(self) -> None:
        """Stop reading ahead (an abandoned iteration leaves no thread behind)."""
        self._executor.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()


class IIDGather:
    """Rows from anywhere in the selection: every selected experience in memory."""

    def __init__(
        self, reader: ExperienceReader, experiences: Sequence[Experience], counts: Sequence[int]
    ) -> None:
        everything = reader.load_many(experiences)  # one Parquet call per part file
        self.arrays = GraspArrays.concatenate([x.arrays for x in everything])
        indices = np.asarray([e.index for e in experiences], dtype=np.int64)
        self.experience = np.repeat(indices, np.asarray(counts, dtype=np.int64))
        self.clouds = {x.experience.index: x.points for x in everything}

    def __call__(self, order: EpochOrder, ranges: list[tuple[int, int]]) -> Gathered:
        rows = np.concatenate([order.iid_positions(start, stop) for start, stop in ranges])
        return self.arrays.take(rows), self.experience[rows], self.clouds

    def close(self) -> None:
        """Nothing runs in the background here."""
