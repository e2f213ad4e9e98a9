"""The epoch order and its partition over ranks and workers (no release needed)."""

from __future__ import annotations

import numpy as np
import pytest

from graspdata.stream.order import EpochOrder, Partition, experience_permutation


def _positions(partition: Partition, skip: int = 0) -> list[list[int]]:
    """Each block of one worker as a list of global positions."""
    return [
        [p for start, stop in ranges for p in range(start, stop)]
        for ranges in partition.chunks(skip)
    ]


def _loader_order(total: int, block: int, rank: int, world: int, workers: int, skip: int = 0):
    """What a DataLoader yields for one rank: one block from each worker in turn."""
    per_worker = [
        _positions(Partition(total, block, rank, world, w, workers), skip) for w in range(workers)
    ]
    order = []
    for k in range(max(len(blocks) for blocks in per_worker)):
        for blocks in per_worker:
            if k < len(blocks):
                order.extend(blocks[k])
    return order


@pytest.mark.parametrize(
    ("total", "block", "world", "workers"),
    [(81, 8, 1, 1), (81, 8, 3, 2), (100, 10, 4, 3), (7, 16, 2, 2), (0, 4, 2, 2), (64, 1, 3, 5)],
)
def test_every_position_exactly_once_over_ranks_and_workers(total, block, world, workers):
    seen = []
    for rank in range(world):
        for worker in range(workers):
            for positions in _positions(Partition(total, block, rank, world, worker, workers)):
                assert 0 < len(positions) <= block
                seen.extend(positions)
    assert sorted(seen) == list(range(total))


@pytest.mark.parametrize(("world", "workers"), [(1, 1), (1, 3), (3, 1), (3, 2)])
def test_a_ranks_loader_order_is_its_blocks_in_epoch_order(world, workers):
    total, block = 83, 5
    lengths = []
    for rank in range(world):
        order = _loader_order(total, block, rank, world, workers)
        assert order == sorted(order)  # increasing positions: experience order kept
        assert order == _loader_order(total, block, rank, world, 1)  # same for any workers
        expected = [p for p in range(total) if (p // block) % world == rank]
        assert order == expected
        assert Partition(total, block, rank, world).rank_length == len(order)
        lengths.append(len(order))
    assert max(lengths) - min(lengths) <= block


@pytest.mark.parametrize("skip", [0, 5, 7, 23, 40])
def test_skipping_resumes_right_after_the_consumed_positions(skip):
    total, block, world, rank = 97, 5, 2, 1
    full = _loader_order(total, block, rank, world, 1)
    for workers in (1, 3):
        assert _loader_order(total, block, rank, world, workers, skip) == full[skip:]


def test_drop_last_drops_only_the_short_final_block():
    assert Partition(23, 5, drop_last=True).num_blocks == 4
    assert Partition(23, 5).num_blocks == 5
    kept = [p for block in _positions(Partition(23, 5, drop_last=True)) for p in block]
    assert kept == list(range(20))


@pytest.mark.parametrize(("total", "block", "world"), [(90, 16, 2), (90, 32, 3), (262, 32, 2)])
def test_drop_last_gives_every_rank_as_many_whole_batches_for_ddp(total, block, world):
    lengths = {Partition(total, block, r, world, drop_last=True).rank_length for r in range(world)}
    assert len(lengths) == 1 and lengths.pop() % block == 0


def test_invalid_partitions_are_rejected():
    with pytest.raises(ValueError):
        Partition(10, 0)
    with pytest.raises(ValueError):
        Partition(10, 2, rank=2, world_size=2)
    with pytest.raises(ValueError):
        Partition(10, 2, worker=1, num_workers=1)
    with pytest.raises(ValueError, match="cannot skip"):
        list(Partition(10, 2).chunks(skip=11))


def test_experience_permutations_depend_on_seed_epoch_and_experience_only():
    base = experience_permutation(0, 0, 3, 50)
    assert sorted(base) == list(range(50))
    assert np.array_equal(base, experience_permutation(0, 0, 3, 50))
    assert not np.array_equal(base, experience_permutation(0, 1, 3, 50))
    assert not np.array_equal(base, experience_permutation(1, 0, 3, 50))
    assert not np.array_equal(base, experience_permutation(0, 0, 4, 50))
    # The same experience orders the same way whatever else is selected.
    alone = EpochOrder([3], [50], seed=0, epoch=0)
    among = EpochOrder([1, 3], [20, 50], seed=0, epoch=0)
    assert np.array_equal(alone.segments(0, 50)[0].rows, among.segments(20, 70)[0].rows)


def test_segments_split_ranges_at_experience_boundaries():
    order = EpochOrder([0, 1, 2, 3], [4, 0, 3, 5], seed=2, epoch=0, shuffle=False)
    segments = order.segments(2, 9)
    assert [(s.slot, s.rows.tolist()) for s in segments] == [
        (0, [2, 3]),
        (2, [0, 1, 2]),
        (3, [0, 1]),
    ]
    assert order.slots_needed([[(2, 9)], [(9, 12)]]) == [0, 2, 3]


def test_iid_positions_permute_the_whole_epoch():
    order = EpochOrder([0, 1], [30, 20], seed=1, epoch=0, iid=True)
    positions = np.concatenate([order.iid_positions(0, 25), order.iid_positions(25, 50)])
    assert sorted(positions) == list(range(50))
    assert not np.array_equal(positions, np.arange(50))
    with pytest.raises(ValueError, match="IID"):
        order.segments(0, 5)


@pytest.mark.parametrize(
    ("total", "block", "world", "workers", "per_turn", "skip"),
    [(200, 4, 1, 2, 8, 0), (200, 4, 2, 3, 4, 13), (97, 5, 3, 2, 16, 0), (10, 4, 1, 4, 8, 0)],
)
def test_turns_ramp_up_and_a_round_robin_over_workers_keeps_local_order(
    total, block, world, workers, per_turn, skip
):
    for rank in range(world):
        turns = [
            list(
                Partition(total, block, rank, world, w, workers, blocks_per_turn=per_turn).turns(
                    skip
                )
            )
            for w in range(workers)
        ]
        loader_order, sizes, index = [], [], 0
        while any(index // workers < len(t) for t in turns):
            worker_turns = turns[index % workers]
            if index // workers < len(worker_turns):
                turn = worker_turns[index // workers]
                sizes.append(len(turn))
                loader_order += [p for ranges in turn for s, e in ranges for p in range(s, e)]
            index += 1
        one = Partition(total, block, rank, world)
        assert loader_order == [
            one.global_position(local) for local in range(skip, one.rank_length)
        ]
        ramp = [min(per_turn, 2 ** (t // workers)) for t in range(len(sizes))]
        assert sizes[:-1] == ramp[:-1] and sizes[-1] <= ramp[-1]  # the last turn may be short
