"""The ordered gather reads ahead a bounded number of experience groups, whatever the pace."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from graspdata.stream import gather
from graspdata.stream.batches import LoadedExperience
from graspdata.stream.columns import GraspArrays
from graspdata.stream.order import EpochOrder

ROWS = 4


@dataclass(frozen=True)
class _Experience:
    index: int

    def num_grasps(self, split: str, only_successful: bool = True) -> int:
        return ROWS


class _CountingReader:
    """Stands in for ``ExperienceReader``: instant reads, counted."""

    split = "train"
    only_successful = True

    def __init__(self) -> None:
        self.read: list[int] = []

    def load_many(self, experiences: list[_Experience]) -> list[LoadedExperience]:
        self.read += [e.index for e in experiences]
        return [
            LoadedExperience(
                e,  # type: ignore[arg-type]
                GraspArrays(
                    np.array([f"{e.index}-{i}" for i in range(ROWS)]),
                    np.zeros((ROWS, 3), np.float32),
                    np.zeros((ROWS, 4), np.float32),
                    np.zeros((ROWS, 2), np.float32),
                    np.ones(ROWS, bool),
                ),
                np.zeros((1, 3), np.float32),
            )
            for e in experiences
        ]


def test_a_slow_consumer_does_not_make_the_read_ahead_pile_up(monkeypatch):
    monkeypatch.setattr(gather, "GROUP_EXPERIENCES", 2)
    n = 40
    experiences = [_Experience(i) for i in range(n)]
    order = EpochOrder(list(range(n)), [ROWS] * n, seed=0, epoch=0)
    reader = _CountingReader()
    ordered = gather.OrderedGather(reader, experiences, order, list(range(n)))  # type: ignore[arg-type]
    try:
        for consumed in range(1, 7):
            ordered(order, [((consumed - 1) * ROWS, consumed * ROWS)])
            time.sleep(0.05)  # every queued read has long finished
            # Groups hold experiences [0], [1, 2], [3, 4], ...: the first is read alone.
            groups_now = 1 + -(-(consumed - 1) // 2)  # the group being gathered
            limit = 1 + 2 * (groups_now + gather.READ_AHEAD - 1)
            assert len(reader.read) <= limit, (consumed, reader.read)
        assert reader.read == list(range(len(reader.read)))  # in order, each once
    finally:
        ordered.close()
