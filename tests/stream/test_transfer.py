"""Packed transfers from workers: layout round trip, slot reuse, pinning in the pin thread."""

from __future__ import annotations

import io
import os
import pickle
import time
from multiprocessing.reduction import ForkingPickler

import numpy as np
import pytest
import torch
import torch.multiprocessing  # noqa: F401  (registers the tensor reductions)
from torch.utils.data._utils.pin_memory import pin_memory

from graspdata.stream import transfer
from graspdata.stream.loader import _Feeder
from graspdata.stream.transfer import PackedBatches, TransferChannel, batch_views, fill, plan


def _batches(count: int, rows: int = 5, seed: int = 0) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [
        {
            "points": rng.random((2, 7, 3), dtype=np.float32),
            "cloud_index": rng.integers(0, 2, rows),
            "joint_angles": rng.random((rows, 20), dtype=np.float32),
            "success": rng.random(rows) > 0.5,
            "grasp_id": np.array([f"obj-{seed}-{i:06d}" for i in range(rows)]),
            "object_id": np.array([b"ycb"] * rows),
        }
        for _ in range(count)
    ]


def _assert_same(got: dict, want: dict) -> None:
    assert got.keys() == want.keys()
    for name, value in want.items():
        if value.dtype.kind in "US":
            assert isinstance(got[name], np.ndarray) and got[name].dtype == value.dtype
            np.testing.assert_array_equal(got[name], value)
        else:
            assert isinstance(got[name], torch.Tensor)
            np.testing.assert_array_equal(got[name].numpy(), value)
            assert got[name].numpy().dtype == value.dtype


def _send(packed: PackedBatches) -> PackedBatches:
    """What the trainer's process unpickles from a worker's message."""
    buffer = io.BytesIO()
    ForkingPickler(buffer, pickle.HIGHEST_PROTOCOL).dump(packed)
    return pickle.loads(buffer.getvalue())


def test_packed_batches_come_back_with_their_dtypes_and_shapes():
    batches = _batches(3)
    for packed in (PackedBatches.pack(batches), _send(PackedBatches.pack(batches, inline=True))):
        assert len(packed) == 3
        for got, want in zip(packed, batches, strict=True):
            _assert_same(got, want)


def test_slots_are_reused_once_handed_back_and_a_new_epoch_frees_them():
    channel = TransferChannel(num_workers=1)
    channel.start_epoch(0)
    for round_ in range(5):  # taken each time: one slot serves them all
        batches = _batches(2, seed=round_)
        message = channel.pack(0, batches)
        assert (message.buffer is not None) == (round_ == 0)  # sent once, then named
        received = _send(message)
        assert received.buffer is None
        for got, want in zip(received, batches, strict=True):  # copied out, slot handed back
            _assert_same(got, want)
    assert len(channel._pool.buffers) == 1

    held = [_send(channel.pack(0, _batches(2, seed=9))) for _ in range(3)]  # none taken yet
    assert len(channel._pool.buffers) == 3  # the worker made new slots instead of waiting
    for packed in held:
        list(packed)
    channel.pack(0, _batches(1))
    assert len(channel._pool.buffers) == 3

    channel.pack(0, _batches(1))  # in flight when the epoch is abandoned
    channel.start_epoch(0)
    assert all(channel._pool.free)


def test_a_batch_kept_by_the_trainer_survives_the_reuse_of_its_slot():
    channel = TransferChannel(num_workers=1)
    first = _batches(1, seed=1)
    kept = next(iter(_send(channel.pack(0, first))))
    for seed in range(2, 6):
        list(_send(channel.pack(0, _batches(1, seed=seed))))  # the same slot, overwritten
    _assert_same(kept, first[0])


def test_a_slot_too_small_for_a_bigger_transfer_is_replaced():
    channel = TransferChannel(num_workers=1)
    list(_send(channel.pack(0, _batches(1, rows=4))))
    big = _batches(1, rows=4000)
    received = _send(channel.pack(0, big))
    _assert_same(next(iter(received)), big[0])
    assert len(channel._pool.buffers) == 1


def test_the_dataloader_pin_step_calls_the_transfer_and_hands_its_slot_back(monkeypatch):
    """``pin_memory=True`` pins in the DataLoader's pin thread, through ``pin_memory``.

    This machine has no accelerator, so page-locked allocation is replaced by a plain
    one; that the DataLoader's pin function reaches the transfer, and that the pinned
    copy releases the slot, is what is tested here.
    """
    pinned_requests = []
    real_empty = torch.empty

    def empty(*args, pin_memory=False, **kwargs):
        pinned_requests.append(pin_memory)
        return real_empty(*args, **kwargs)

    monkeypatch.setattr(torch, "empty", empty)
    channel = TransferChannel(num_workers=1)
    batches = _batches(2)
    pinned = pin_memory(_send(channel.pack(0, batches)))
    assert isinstance(pinned, PackedBatches) and pinned.slot is None
    assert pinned_requests[-1] is True
    for got, want in zip(pinned, batches, strict=True):
        _assert_same(got, want)
    channel.pack(0, batches)
    assert len(channel._pool.buffers) == 1  # the pinned copy handed the slot back


@pytest.mark.skipif(not torch.accelerator.is_available(), reason="needs an accelerator")
def test_pinned_transfer_is_page_locked():
    channel = TransferChannel(num_workers=1)
    pinned = _send(channel.pack(0, _batches(1))).pin_memory()
    assert pinned.buffer.is_pinned()
    assert all(t.is_pinned() for t in next(iter(pinned)).values() if torch.is_tensor(t))


@pytest.fixture(autouse=True)
def _restore_sharing_strategy():
    """A worker's pool switches its process to sharing by name; keep this process as it was."""
    strategy = torch.multiprocessing.get_sharing_strategy()
    yield
    torch.multiprocessing.set_sharing_strategy(strategy)


def test_each_name_is_one_run_and_other_shapes_get_views_of_their_own():
    batches = _batches(3)
    batches[1]["joint_angles"] = np.ones((5, 16), np.float32)  # another row shape
    layouts, nbytes = plan(batches)
    for name in ("points", "success"):  # batch after batch, no gap
        offsets = [layout[name][0] for layout in layouts]
        sizes = [batch[name].nbytes for batch in batches]
        assert offsets[1:] == [o + s for o, s in zip(offsets, sizes, strict=False)][:-1]
    buffer = torch.zeros(nbytes, dtype=torch.uint8)
    fill(buffer, batches, layouts)
    for got, want in zip(batch_views(buffer, layouts), batches, strict=True):
        _assert_same(got, want)


def test_a_copy_buffer_is_reused_only_once_no_batch_refers_to_it(monkeypatch):
    monkeypatch.setattr(transfer, "_COPY_BUFFERS", [])
    if transfer._storage_use_count is None:
        pytest.skip("this torch has no storage use count: copy buffers are never reused")
    channel = TransferChannel(num_workers=1, arena_slots=2, arena_bytes=1 << 20)

    def received(seed: int) -> list[dict]:
        return list(_send(channel.pack(0, _batches(2, seed=seed))))

    first = received(1)
    address = first[0]["joint_angles"].untyped_storage().data_ptr()
    del first
    again = received(2)  # nothing held: the same memory
    assert again[0]["joint_angles"].untyped_storage().data_ptr() == address
    tensor, strings = again[1]["joint_angles"].clone(), again[1]["grasp_id"].copy()
    held_tensor, held_strings = again[1]["joint_angles"], again[0]["grasp_id"]
    del again
    for seed in range(3, 6):  # each needs another buffer while the two are held
        later = received(seed)
        assert later[0]["joint_angles"].untyped_storage().data_ptr() != address
    assert torch.equal(held_tensor, tensor)
    np.testing.assert_array_equal(held_strings, _batches(2, seed=2)[0]["grasp_id"])
    del held_tensor, later
    assert received(7)[0]["joint_angles"].untyped_storage().data_ptr() != address  # strings
    np.testing.assert_array_equal(strings, _batches(2, seed=2)[1]["grasp_id"])
    del held_strings
    assert received(8)[0]["joint_angles"].untyped_storage().data_ptr() == address


def test_arena_slots_need_no_named_segment_and_serve_the_next_channel(monkeypatch):
    monkeypatch.setattr(transfer, "_SPARE_REGIONS", [])
    channel = TransferChannel(num_workers=2, arena_slots=2, arena_bytes=1 << 20)
    message = channel.pack(1, _batches(2))
    assert message.buffer is None and message.slot[1] == transfer.ARENA  # nothing to send
    for got, want in zip(_send(message), _batches(2), strict=True):
        _assert_same(got, want)
    assert channel.received == {}
    regions = {id(region) for worker in channel._regions for region in worker}
    channel.recycle()
    reused = TransferChannel(num_workers=2, arena_slots=2, arena_bytes=1 << 20)
    assert {id(region) for worker in reused._regions for region in worker} == regions
    reused.pack(0, _batches(1, rows=40000))  # bigger than a region: a named slot
    assert len(reused._pool.buffers) == 1


def test_the_feeder_keeps_two_ready_stops_while_full_and_hands_on_an_error():
    produced = []

    def items():
        for index in range(10):
            produced.append(index)
            yield index

    feeder = _Feeder(items())
    iterator = iter(feeder)
    assert next(iterator) == 0
    waiting = 1 + _Feeder.READY_TRANSFERS + 1  # taken, ready, and one waiting to be put
    deadline = time.perf_counter() + 10
    while len(produced) < waiting and time.perf_counter() < deadline:
        time.sleep(0.01)
    time.sleep(0.05)  # would it read on? (it must not while two are ready)
    assert len(produced) == waiting
    started = time.perf_counter()
    feeder.stop()
    assert time.perf_counter() - started < 1 and not feeder._thread.is_alive()

    def failing():
        yield 1
        raise OSError("worker read failed")

    iterator = iter(_Feeder(failing()))
    assert next(iterator) == 1
    with pytest.raises(OSError, match="worker read failed"):
        next(iterator)
    assert list(_Feeder(iter(range(5)))) == [0, 1, 2, 3, 4]


def test_a_batch_moved_to_shared_memory_keeps_its_buffer_from_reuse(monkeypatch):
    """A tensor sent to another process shares the whole copy buffer: never reuse it."""
    if transfer._storage_use_count is None:
        pytest.skip("this torch has no storage use count: copy buffers are never reused")
    monkeypatch.setattr(transfer, "_COPY_BUFFERS", [])
    channel = TransferChannel(num_workers=1, arena_slots=2, arena_bytes=1 << 20)
    sent = list(_send(channel.pack(0, _batches(2, seed=1))))[0]["joint_angles"]
    sent.share_memory_()  # what pickling it for another process does
    address = sent.untyped_storage().data_ptr()
    del sent
    later = list(_send(channel.pack(0, _batches(2, seed=2))))
    assert later[0]["joint_angles"].untyped_storage().data_ptr() != address
    assert not any(b.untyped_storage().is_shared() for b in transfer._COPY_BUFFERS)


def test_mixed_dtypes_and_ranks_under_one_name_round_trip():
    batches = [
        {"value": np.arange(3, dtype=np.int8), "scalar": np.array(5, np.int64)},
        {"value": np.arange(3, dtype=np.float32), "scalar": np.arange(2, dtype=np.int64)},
        {"value": np.zeros((0, 2), np.float64), "scalar": np.array(7, np.int64)},
    ]
    layouts, nbytes = plan(batches)
    buffer = torch.zeros(nbytes, dtype=torch.uint8)
    fill(buffer, batches, layouts)
    for got, want in zip(batch_views(buffer, layouts), batches, strict=True):
        _assert_same(got, want)


def test_a_worker_keeps_its_descriptors_from_the_programs_it_starts():
    """A spawned worker's inheritable sentinel must not reach torch's shm manager."""
    read_end, write_end = os.pipe()
    try:
        os.set_inheritable(write_end, True)  # as multiprocessing passes a spawned child's
        transfer._keep_descriptors_from_children()
        assert not os.get_inheritable(write_end)
    finally:
        os.close(read_end)
        os.close(write_end)
