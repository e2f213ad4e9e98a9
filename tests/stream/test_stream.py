"""ExperienceStream: order, exact-once over workers and ranks, modes, resume, IID view."""

from __future__ import annotations

import multiprocessing
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc
import pytest
import torch
from torch.utils.data import DataLoader

from graspdata.stream import (
    ExperienceStream,
    ReleaseFormatError,
    StreamLoader,
    collate_grasps,
    collate_grasps_stacked_clouds,
    open_release,
    transfer,
)
from graspdata.transforms import Augmentation

FIELDS = ("wrist_translation", "wrist_quaternion_wxyz", "joint_angles")


def reference(release, split="train", only_successful=True) -> dict[int, list[str]]:
    """Grasp ids of each experience's split, read with pyarrow alone (release order)."""
    ids = {}
    for experience in release.experiences():
        table = experience.read_grasps(["grasp_id", "split", "success"])
        mask = pc.equal(table.column("split"), split)
        if only_successful:
            mask = pc.and_(mask, table.column("success"))
        ids[experience.index] = table.filter(mask).column("grasp_id").to_pylist()
    return ids


def ids_of(batches) -> list[str]:
    return [grasp_id for batch in batches for grasp_id in batch["grasp_id"].tolist()]


def experiences_of(batches) -> list[int]:
    return [e for batch in batches for e in batch["experience"].tolist()]


def test_experiences_come_in_order_each_shuffled_by_seed_and_epoch(release):
    expected = reference(release)
    batches = list(ExperienceStream(release, batch_size=8, seed=3))
    experiences = experiences_of(batches)
    assert experiences == sorted(experiences)  # every sample of e_1 before any of e_2 ...
    ids = ids_of(batches)
    start = 0
    for index, grasp_ids in expected.items():
        chunk = ids[start : start + len(grasp_ids)]
        assert sorted(chunk) == sorted(grasp_ids)
        assert set(experiences[start : start + len(grasp_ids)]) == {index}
        start += len(grasp_ids)
    assert start == len(ids)
    assert ids != [i for grasp_ids in expected.values() for i in grasp_ids]  # shuffled
    assert ids == ids_of(ExperienceStream(release, batch_size=8, seed=3))
    assert ids != ids_of(ExperienceStream(release, batch_size=8, seed=3, epoch=1))
    assert ids != ids_of(ExperienceStream(release, batch_size=8, seed=4))
    unshuffled = ids_of(ExperienceStream(release, batch_size=8, shuffle=False))
    assert unshuffled == [i for grasp_ids in expected.values() for i in grasp_ids]


def test_set_epoch_reshuffles_like_a_fresh_stream(release):
    stream = ExperienceStream(release, batch_size=16)
    stream.set_epoch(2)
    assert ids_of(stream) == ids_of(ExperienceStream(release, batch_size=16, epoch=2))


def test_samples_hold_the_release_values(release):
    experience = release.experiences()[2]
    table = experience.read_grasps(["grasp_id", "split", *FIELDS])
    by_id = {row["grasp_id"]: row for row in table.to_pylist()}
    stream = ExperienceStream(release, "test", experiences=[2])
    samples = list(stream)
    assert len(samples) == experience.num_grasps("test") == len(stream)
    for sample in samples:
        row = by_id[sample["grasp_id"]]
        assert row["split"] == "test"
        for name in FIELDS:
            value = np.asarray(row[name])
            if name == "wrist_quaternion_wxyz" and value[0] < 0:
                value = -value  # the same rotation, in the w >= 0 hemisphere samples use
            assert np.allclose(sample[name].numpy(), value)
        assert sample["points"].shape == (release.points_per_cloud, 3)
        assert np.array_equal(sample["points"].numpy(), experience.points)
        assert sample["experience"] == 2 and sample["object_id"] == experience.object_id
        assert sample["success"] is True


@pytest.mark.parametrize("clouds", ["per_batch", "per_sample"])
def test_batched_mode_yields_the_per_sample_mode_samples_in_order(release, clouds):
    batched = list(ExperienceStream(release, batch_size=10, seed=1, clouds=clouds))
    samples = list(ExperienceStream(release, loader_batch_size=10, seed=1, clouds=clouds))
    assert ids_of(batched) == [s["grasp_id"] for s in samples]
    collate = collate_grasps if clouds == "per_batch" else collate_grasps_stacked_clouds
    for index, batch in enumerate(batched):
        again = collate(samples[index * 10 : (index + 1) * 10])
        assert set(again) == set(batch)
        for name, value in batch.items():
            if isinstance(value, torch.Tensor):
                assert torch.equal(value, again[name]), name
            else:
                assert value.tolist() == again[name].tolist(), name
        cloud_rows = batch["points"][batch["cloud_index"]]
        for row, experience in zip(cloud_rows, batch["experience"].tolist(), strict=True):
            assert np.array_equal(row.numpy(), release.experiences()[experience].points)
    per_batch_rows = [len(b["points"]) for b in batched]
    if clouds == "per_batch":  # one cloud per experience present, not per sample
        assert per_batch_rows == [len(set(b["experience"].tolist())) for b in batched]
    else:
        assert per_batch_rows == [len(b["experience"]) for b in batched]


@pytest.mark.filterwarnings("ignore:This DataLoader will create 3 worker processes")
@pytest.mark.parametrize("batched", [True, False])
def test_workers_yield_every_sample_once_in_the_single_process_order(release, batched):
    options = {"batch_size": 6} if batched else {"loader_batch_size": 6}
    single_batches = list(StreamLoader(ExperienceStream(release, seed=2, **options)))
    single = ids_of(single_batches)
    cases = ((1, 3, False), (2, None, True), (2, None, False), (2, 1, True), (2, 3, False))
    for workers, per_transfer, persistent in (*cases, (3, 2, True)):
        if per_transfer is not None and not batched:
            continue
        loader = StreamLoader(
            ExperienceStream(release, seed=2, **options),
            num_workers=workers,
            batches_per_transfer=per_transfer,
            persistent_workers=persistent,
        )
        batches = list(loader)  # all held at once: a reused slot must not change any
        assert ids_of(batches) == single, (workers, per_transfer, persistent)
        assert [len(b["experience"]) for b in batches] == [
            len(b["experience"]) for b in single_batches
        ]
        for got, want in zip(batches, single_batches, strict=True):
            for name in (*FIELDS, "points", "cloud_index", "success", "experience"):
                assert torch.equal(got[name], want[name]), name
                assert got[name].dtype == want[name].dtype
    plain = DataLoader(
        ExperienceStream(release, seed=2, loader_batch_size=6),
        batch_size=6,
        num_workers=2,
        collate_fn=collate_grasps,
    )
    assert ids_of(plain) == single
    assert sorted(single) == sorted(i for ids in reference(release).values() for i in ids)


def test_ranks_share_the_epoch_exactly_once_each_in_experience_order(release):
    everything = sorted(i for ids in reference(release).values() for i in ids)
    seen, lengths = [], []
    for rank in range(3):
        stream = ExperienceStream(release, batch_size=4, seed=5, rank=rank, world_size=3)
        batches = list(StreamLoader(stream, num_workers=2))
        experiences = experiences_of(batches)
        assert experiences == sorted(experiences)
        assert ids_of(batches) == ids_of(
            ExperienceStream(release, batch_size=4, seed=5, rank=rank, world_size=3)
        )
        assert len(stream) == len(batches) and stream.num_samples == len(experiences)
        seen += ids_of(batches)
        lengths.append(len(batches))
    assert sorted(seen) == everything  # no duplicates, none missing
    assert max(lengths) - min(lengths) <= 1


@pytest.mark.parametrize(("workers", "per_transfer"), [(0, None), (2, None), (2, 2)])
def test_resume_mid_epoch_continues_after_the_consumed_samples(release, workers, per_transfer):
    def stream():
        return ExperienceStream(release, batch_size=7, seed=9, epoch=1)

    full = ids_of(stream())
    loader = StreamLoader(stream(), num_workers=workers, batches_per_transfer=per_transfer)
    consumed = []
    for index, batch in enumerate(loader):
        consumed += batch["grasp_id"].tolist()
        if index == 4:
            state = loader.state_dict()
            break
    assert state["samples_consumed"] == 35 and state["epoch"] == 1
    resumed = StreamLoader(stream(), num_workers=workers, batches_per_transfer=per_transfer)
    resumed.load_state_dict(state)
    rest = ids_of(resumed)
    assert consumed + rest == full
    assert resumed.state_dict()["samples_consumed"] == len(full)
    # the resume point served that pass alone: the next one is the whole epoch again
    assert ids_of(resumed) == full
    assert len(resumed) == -(-len(full) // 7)


def test_per_sample_resume_from_the_stream_itself(release):
    full = [s["grasp_id"] for s in ExperienceStream(release, seed=1)]
    stream = ExperienceStream(release, seed=1)
    iterator = iter(stream)
    head = [next(iterator)["grasp_id"] for _ in range(33)]
    state = stream.state_dict()
    fresh = ExperienceStream(release, seed=1)
    fresh.load_state_dict(state)
    assert len(fresh) == len(full) - 33
    assert head + [s["grasp_id"] for s in fresh] == full
    assert [s["grasp_id"] for s in fresh] == full


def test_a_state_of_another_configuration_is_refused(release):
    state = ExperienceStream(release, batch_size=8, seed=1).state_dict()
    for other in (
        ExperienceStream(release, batch_size=8, seed=2),
        ExperienceStream(release, batch_size=4, seed=1),
        ExperienceStream(release, "val", batch_size=8, seed=1),
        ExperienceStream(release, batch_size=8, seed=1, rank=1, world_size=2),
        ExperienceStream(release, batch_size=8, seed=1, augmentation=Augmentation()),
        ExperienceStream(release, batch_size=8, seed=1, clouds="per_sample"),
    ):
        with pytest.raises(ValueError, match="does not match"):
            other.load_state_dict(state)
    with pytest.raises(ValueError, match="format"):
        ExperienceStream(release).load_state_dict({"format": "other"})
    del state["drop_last"]
    with pytest.raises(ValueError, match="lacks drop_last"):
        ExperienceStream(release, batch_size=8, seed=1).load_state_dict(state)


def test_selected_experiences_keep_their_own_order(release):
    full = ExperienceStream(release, batch_size=1000, seed=4)
    both = next(iter(full))
    chosen = next(iter(ExperienceStream(release, batch_size=1000, seed=4, experiences=[3, 1])))
    assert sorted(set(chosen["experience"].tolist())) == [1, 3]
    keep = np.isin(both["experience"].numpy(), [1, 3])
    assert chosen["grasp_id"].tolist() == both["grasp_id"][keep].tolist()
    with pytest.raises(ValueError, match="experience indices"):
        ExperienceStream(release, experiences=[7])


def test_iid_view_mixes_experiences_and_covers_each_sample_once(release):
    batches = list(ExperienceStream(release, batch_size=16, iid=True, seed=0))
    ids = ids_of(batches)
    assert sorted(ids) == sorted(i for ids in reference(release).values() for i in ids)
    experiences = experiences_of(batches)
    assert experiences != sorted(experiences)
    assert max(len(set(b["experience"].tolist())) for b in batches) > 1
    assert ids == ids_of(ExperienceStream(release, batch_size=16, iid=True, seed=0))
    workers = ids_of(
        StreamLoader(ExperienceStream(release, batch_size=16, iid=True), num_workers=2)
    )
    assert workers == ids
    for batch in batches:  # every sample points at its own experience's cloud
        for row, experience in zip(
            batch["points"][batch["cloud_index"]], batch["experience"].tolist(), strict=True
        ):
            assert np.array_equal(row.numpy(), release.experiences()[experience].points)


def test_failures_stream_only_when_asked(release_with_failures):
    release = release_with_failures
    successes = list(ExperienceStream(release, batch_size=1000, shuffle=False))
    assert all(b["success"].all() for b in successes)
    assert ids_of(successes) == [i for ids in reference(release).values() for i in ids]
    everything = list(
        ExperienceStream(release, batch_size=1000, shuffle=False, only_successful=False)
    )
    assert ids_of(everything) == [
        i for ids in reference(release, only_successful=False).values() for i in ids
    ]
    success = torch.cat([b["success"] for b in everything])
    translation = torch.cat([b["wrist_translation"] for b in everything])
    assert not success.all()
    unsettled = torch.isnan(translation).any(dim=1)
    assert not (unsettled & success).any()  # successes always have a settled pose


def test_augmented_batches_are_seeded_and_rotate_cloud_and_pose_together(release):
    plain = next(iter(ExperienceStream(release, batch_size=12, seed=6)))
    stream = ExperienceStream(
        release, batch_size=12, seed=6, augmentation=Augmentation.rotation_only()
    )
    rotated = next(iter(stream))
    assert torch.equal(rotated["points"], next(iter(stream))["points"])  # seeded
    assert rotated["grasp_id"].tolist() == plain["grasp_id"].tolist()
    assert not torch.allclose(rotated["points"], plain["points"])
    assert torch.equal(rotated["joint_angles"], plain["joint_angles"])

    def wrist_to_cloud(batch):  # nearest cloud point to each wrist, metres
        clouds = batch["points"][batch["cloud_index"]]
        return torch.cdist(batch["wrist_translation"][:, None], clouds).amin(dim=(1, 2))

    assert torch.allclose(wrist_to_cloud(rotated), wrist_to_cloud(plain), atol=1e-5)
    jittered = next(
        iter(ExperienceStream(release, batch_size=12, seed=6, augmentation=Augmentation()))
    )
    shift = (jittered["points"] - rotated["points"]).abs()
    assert shift.max() > 0


def test_invalid_streams_are_rejected(release):
    with pytest.raises(ValueError, match="split"):
        ExperienceStream(release, "training")
    with pytest.raises(ValueError, match="clouds"):
        ExperienceStream(release, clouds="none")
    with pytest.raises(ValueError, match="not both"):
        ExperienceStream(release, batch_size=4, loader_batch_size=4)
    with pytest.raises(ValueError, match="rank"):
        ExperienceStream(release, rank=2, world_size=2)
    with pytest.raises(ValueError, match="set by the stream"):
        StreamLoader(ExperienceStream(release), batch_size=3)


@pytest.mark.parametrize("per_transfer", [None, 2])
def test_persistent_workers_follow_the_epochs_and_resume(release, per_transfer):
    """Workers that outlive an epoch see set_epoch and load_state_dict (real processes)."""

    def stream():
        return ExperienceStream(release, batch_size=5, seed=4)

    def epoch_ids(epoch: int) -> list[str]:
        reference_stream = stream()
        reference_stream.set_epoch(epoch)
        return ids_of(reference_stream)

    loader = StreamLoader(stream(), num_workers=2, batches_per_transfer=per_transfer)
    assert loader.persistent_workers  # the default with workers, unlike DataLoader's
    for epoch in (0, 1, 2):
        loader.stream.set_epoch(epoch)
        assert ids_of(loader) == epoch_ids(epoch), epoch
    assert epoch_ids(1) != epoch_ids(2)  # epochs really differ, so the test can fail
    loader.stream.set_epoch(3)
    head = []
    for index, batch in enumerate(loader):
        head += batch["grasp_id"].tolist()
        if index == 2:
            state = loader.state_dict()
            break
    resumed = StreamLoader(
        stream(), num_workers=2, persistent_workers=True, batches_per_transfer=per_transfer
    )
    resumed.load_state_dict(state)
    assert head + ids_of(resumed) == epoch_ids(3)
    loader.load_state_dict(state)  # the same persistent workers, sent back mid-epoch
    assert head + ids_of(loader) == epoch_ids(3)


def test_close_stops_the_kept_workers_and_a_later_iteration_starts_new_ones(release):
    def workers() -> list[int]:
        return [child.pid for child in multiprocessing.active_children()]

    before = workers()
    want = ids_of(ExperienceStream(release, batch_size=5))
    with StreamLoader(ExperienceStream(release, batch_size=5), num_workers=2) as loader:
        assert ids_of(loader) == want
        kept = [pid for pid in workers() if pid not in before]
        assert len(kept) == 2  # persistent: alive between epochs
        loader.close()
        assert not [pid for pid in workers() if pid in kept]
        assert ids_of(loader) == want  # new workers
        assert len([pid for pid in workers() if pid not in before]) == 2
    assert workers() == before  # the with block closed it


def test_fresh_workers_stop_when_a_worker_fails(release_path, tmp_path):
    """A kept traceback must not keep them: the next epoch's forks would inherit them."""
    root = Path(shutil.copytree(release_path, tmp_path / "release"))
    part = sorted((root / "grasps").glob("*.parquet"))[-1]
    data = bytearray(part.read_bytes())
    footer = int.from_bytes(data[-8:-4], "little") + 8
    data[4 : len(data) - footer] = bytes(len(data) - footer - 4)  # pages gone, footer kept
    part.write_bytes(bytes(data))
    before = multiprocessing.active_children()
    loader = StreamLoader(
        ExperienceStream(open_release(root), batch_size=5),
        num_workers=2,
        persistent_workers=False,
    )
    errors = []
    for _ in range(2):
        try:
            list(loader)
        except ReleaseFormatError as error:
            errors.append(error)  # held, as a trainer's handler may hold it
        assert [c for c in multiprocessing.active_children() if c not in before] == []
    assert len(errors) == 2


def test_a_setting_changed_between_epochs_reaches_kept_workers(release):
    augmentation = Augmentation()
    loader = StreamLoader(
        ExperienceStream(release, batch_size=5, augmentation=augmentation), num_workers=2
    )
    augmented = [b["points"].clone() for b in loader]
    loader.stream.augmentation = None  # the workers' copies still had it
    plain = [b["points"] for b in loader]
    want = [b["points"] for b in ExperienceStream(release, batch_size=5)]
    assert all(torch.equal(g, w) for g, w in zip(plain, want, strict=True))
    assert not all(torch.equal(a, w) for a, w in zip(augmented, want, strict=True))
    loader.close()


@pytest.mark.parametrize("persistent", [True, False])
def test_close_during_an_iteration_stops_its_workers_and_says_so(release, persistent):
    before = multiprocessing.active_children()
    loader = StreamLoader(
        ExperienceStream(release, batch_size=5),
        num_workers=2,
        batches_per_transfer=1,
        persistent_workers=persistent,
    )
    iteration = iter(loader)
    next(iteration)
    loader.close()
    assert [c for c in multiprocessing.active_children() if c not in before] == []
    with pytest.raises(RuntimeError, match="closed during the iteration"):
        list(iteration)


def test_an_in_process_iteration_keeps_its_epochs_augmentation(release):
    def stream() -> ExperienceStream:
        return ExperienceStream(release, batch_size=5, augmentation=Augmentation())

    want = [b["points"] for b in stream()]
    changed = stream()
    got = []
    for index, batch in enumerate(changed):
        got.append(batch["points"])
        if index == 0:
            changed.set_epoch(5)  # for the next iteration
    assert all(torch.equal(g, w) for g, w in zip(got, want, strict=True))


@pytest.mark.parametrize("workers", [0, 2])
def test_a_checkpoint_after_a_change_during_an_iteration_is_the_change(release, workers):
    """state_dict() names where the next iteration starts: the epoch or state just set."""

    def stream() -> ExperienceStream:
        return ExperienceStream(release, batch_size=5, seed=3)

    loader = StreamLoader(stream(), num_workers=workers)
    saved = {**loader.state_dict(), "samples_consumed": 40}
    for index, _ in enumerate(loader):
        if index == 0:
            loader.stream.set_epoch(5)
        if index == 1:
            assert loader.state_dict()["epoch"] == 5
    state = loader.state_dict()
    assert (state["epoch"], state["samples_consumed"]) == (5, 0)
    resumed = StreamLoader(stream(), num_workers=workers)
    resumed.load_state_dict(state)
    assert ids_of(resumed) == ids_of(ExperienceStream(release, batch_size=5, seed=3, epoch=5))
    for index, _ in enumerate(loader):
        if index == 0:
            loader.load_state_dict(saved)
    assert loader.state_dict() == saved  # no "outside this rank's epoch"


def _slow_second_worker(worker_id: int) -> None:
    if worker_id == 1:
        time.sleep(0.5)  # its part of the epoch starts after the trainer's set_epoch


@pytest.mark.parametrize("persistent", [True, False])
def test_set_epoch_during_an_iteration_is_for_the_next_one(release, persistent):
    """As a sampler's set_epoch: a worker that starts late still yields this epoch."""

    def epoch_ids(epoch: int) -> list[str]:
        return ids_of(ExperienceStream(release, batch_size=5, seed=3, epoch=epoch))

    loader = StreamLoader(
        ExperienceStream(release, batch_size=5, seed=3),
        num_workers=2,
        batches_per_transfer=1,
        persistent_workers=persistent,
        worker_init_fn=_slow_second_worker,
    )
    state = {**loader.state_dict(), "samples_consumed": 40}
    for change in (lambda: loader.stream.set_epoch(5), lambda: loader.load_state_dict(state)):
        loader.stream.set_epoch(0)
        got = []
        for index, batch in enumerate(loader):
            got += batch["grasp_id"].tolist()
            if index == 0:
                change()
        assert got == epoch_ids(0)
    assert ids_of(loader) == epoch_ids(0)[40:]  # the state's resume point, now
    loader.stream.set_epoch(5)
    assert ids_of(loader) == epoch_ids(5) != epoch_ids(0)


def test_persistent_workers_of_two_ranks_share_each_epoch_exactly_once(release):
    everything = sorted(i for ids in reference(release).values() for i in ids)
    loaders = [
        StreamLoader(
            ExperienceStream(release, batch_size=4, seed=6, rank=rank, world_size=2),
            num_workers=2,
            persistent_workers=True,
            batches_per_transfer=2,
        )
        for rank in (0, 1)
    ]
    for epoch in (0, 1):
        seen = []
        for loader in loaders:
            loader.stream.set_epoch(epoch)
            fresh = ExperienceStream(
                release, batch_size=4, seed=6, rank=loader.stream.rank, world_size=2
            )
            fresh.set_epoch(epoch)
            ids = ids_of(loader)
            assert ids == ids_of(fresh)
            seen += ids
        assert sorted(seen) == everything


def test_the_default_transfer_holds_about_8_mib_of_whole_batches(release):
    from graspdata.stream.loader import TRANSFER_BYTES, default_batches_per_transfer

    points = release.manifest.counts.points_per_cloud
    per_batch = default_batches_per_transfer(ExperienceStream(release, batch_size=512))
    per_sample = ExperienceStream(release, batch_size=512, clouds="per_sample")
    assert 16 <= per_batch <= TRANSFER_BYTES // (512 * 232)
    # a cloud per sample: one batch of 512 is already 512 clouds of ``points`` xyz floats
    expected = max(1, TRANSFER_BYTES // (512 * (256 + 12 * points)))
    assert default_batches_per_transfer(per_sample) == expected
    assert StreamLoader(per_sample, num_workers=1).batches_per_transfer == expected
    # the IID view mixes experiences: a batch may hold a cloud of each
    iid = ExperienceStream(release, batch_size=512, iid=True)
    clouds = min(512, len(iid.experiences))
    assert default_batches_per_transfer(iid) == max(
        1, TRANSFER_BYTES // (512 * 256 + clouds * 12 * points)
    )


def test_forked_workers_use_the_arena_and_a_clean_epoch_hands_it_on(release, monkeypatch):
    """Real workers fill the pre-fork slots; only an epoch every worker finished recycles."""
    monkeypatch.setattr(transfer, "_SPARE_REGIONS", [])
    persistent = StreamLoader(
        ExperienceStream(release, batch_size=5), num_workers=2, persistent_workers=True
    )
    for epoch in (0, 1):
        persistent.stream.set_epoch(epoch)
        assert ids_of(persistent) == ids_of(ExperienceStream(release, batch_size=5, epoch=epoch))
    assert persistent._channel is not None and persistent._channel.received == {}  # no names

    fresh = StreamLoader(
        ExperienceStream(release, batch_size=5), num_workers=2, persistent_workers=False
    )
    for index, _ in enumerate(fresh):
        if index == 1:
            break  # abandoned: a worker may still be filling a slot
    assert transfer._SPARE_REGIONS == []
    assert ids_of(fresh) == ids_of(ExperienceStream(release, batch_size=5))
    assert len(transfer._SPARE_REGIONS) == 2 * (fresh.prefetch_factor + 2)


@pytest.mark.slow
@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_workers_of_other_start_methods_name_their_slots(release, context):
    """Without fork no arena is inherited: the workers' named slots carry the same samples.

    And the workers stop at once: torch's shm manager, started by a worker's first named
    slot, held the worker's exit sentinel, so each worker's shutdown waited out 5 s.
    """
    start = time.perf_counter()
    loader = StreamLoader(
        ExperienceStream(release, batch_size=5, seed=3),
        num_workers=2,
        multiprocessing_context=context,
        persistent_workers=True,
    )
    assert ids_of(loader) == ids_of(ExperienceStream(release, batch_size=5, seed=3))
    assert loader._channel is not None and loader._channel.arena == [[], []]
    assert loader._channel.received  # the workers' slots arrived by name
    del loader  # shuts its persistent workers down
    assert time.perf_counter() - start < 10.0  # two workers' 5 s waits would exceed it


def test_a_newer_iteration_replaces_an_unfinished_one_and_keeps_its_channel(release, monkeypatch):
    monkeypatch.setattr(transfer, "_SPARE_REGIONS", [])
    loader = StreamLoader(
        ExperienceStream(release, batch_size=5),
        num_workers=2,
        batches_per_transfer=1,
        persistent_workers=False,
    )
    want = ids_of(ExperienceStream(release, batch_size=5))
    first = iter(loader)
    head = [next(first) for _ in range(3)]
    second = iter(loader)
    second_head = [next(second)]
    later = loader._channel
    with pytest.raises(RuntimeError, match="replaced by a newer iteration"):
        list(first)  # as a DataLoader with persistent workers, the newer one takes over
    assert head and loader._channel is later and all(later.arena)
    assert ids_of(second_head + list(second)) == want


def test_a_forked_child_does_not_share_the_parents_spare_regions(release, monkeypatch):
    monkeypatch.setattr(transfer, "_SPARE_REGIONS", [])
    fresh = StreamLoader(
        ExperienceStream(release, batch_size=5), num_workers=2, persistent_workers=False
    )
    list(fresh)
    assert transfer._SPARE_REGIONS
    pid = os.fork()
    if pid == 0:  # the child: another trainer process started by fork
        os._exit(0 if not transfer._SPARE_REGIONS and not transfer._COPY_BUFFERS else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert transfer._SPARE_REGIONS  # the parent keeps its own
