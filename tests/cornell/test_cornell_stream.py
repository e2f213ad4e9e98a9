"""Tasks as torch datasets: crops, seeded augmentation that moves labels with pixels."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from graspdata.cornell.benchmarks import build_benchmark, validation_size, write_benchmark
from graspdata.cornell.reader import CornellFormatError, open_cornell
from graspdata.cornell.rectangles import Grasp, angle_difference
from graspdata.cornell.stream import (
    Augmentation,
    CornellTaskDataset,
    benchmark_experiences,
    collate_samples,
    whole_dataset_split,
)
from graspdata.cornell.writer import CornellRecord, write_cornell
from tests.cornell.tree import WIDTH5_TASKS, rgb_image


@pytest.fixture
def source(cornell_root):
    return open_cornell(cornell_root)


def test_full_image_samples_are_the_source(source):
    dataset = CornellTaskDataset(source, [197, 200], output_size=None, with_maps=True)
    sample = dataset[0]
    assert sample["image_id"] == 197
    assert torch.equal(
        sample["rgb"], torch.from_numpy(rgb_image(197) / np.float32(255)).permute(2, 0, 1)
    )
    assert sample["depth"].shape == (1, 40, 60)
    assert sample["rectangles"].shape == (7, 4, 2)
    assert sample["quality"].shape == (1, 40, 60) and sample["quality"].max() == 1.0
    assert {"angle", "cos2", "sin2", "width"} <= set(sample)


def test_validation_crop_is_a_whole_pixel_window_around_the_rectangles(source):
    # Image 197: corners average to row 19 and col 5 + mean(widths)/2 = 16.21 -> 16,
    # so a 20 px crop starts at (19 - 10, 16 - 10) = (9, 6).
    dataset = CornellTaskDataset(source, [197], output_size=20)
    sample = dataset[0]
    expected = rgb_image(197)[9:29, 6:26].astype(np.float32) / 255
    assert torch.equal(sample["rgb"], torch.from_numpy(expected).permute(2, 0, 1))
    original = source.rectangles(197).rectangles[0].points
    assert np.allclose(sample["rectangles"][0].numpy(), original - [9, 6])


def blob_source(tmp_path):
    """One 64 x 96 image: black, with a white filled grasp rectangle and known points."""
    rectangle = Grasp((30.0, 45.0), 0.4, 24.0, 10.0).to_rectangle()
    rgb = np.zeros((64, 96, 3), dtype=np.uint8)
    rows, cols = rectangle.polygon_pixels((64, 96))
    rgb[rows, cols] = 255
    points = np.ones((64, 96, 3)) * 400.0
    record = CornellRecord(500, rgb, points, [rectangle], object_id=1, category="box")
    return open_cornell(write_cornell([record], tmp_path / "blob"), round_to_pixels=False)


def blob_axis(rows, cols):
    """Screen angle (anticlockwise) of the long axis of a set of pixels."""
    x, y = cols - cols.mean(), -(rows - rows.mean())
    values, vectors = np.linalg.eigh(np.cov(np.stack([x, y])))
    vx, vy = vectors[:, np.argmax(values)]
    return math.atan2(vy, vx)


def test_augmentation_moves_rectangles_with_the_pixels(tmp_path):
    source = blob_source(tmp_path)
    original = source.rectangles(500).rectangles[0]
    augmentation = Augmentation(max_rotation=math.pi, zoom_range=(0.6, 1.0), max_shift_px=6)
    dataset = CornellTaskDataset(
        source, [500], output_size=48, augmentation=augmentation, samples_per_image=6, seed=3
    )
    angles = set()
    for index in range(len(dataset)):
        sample = dataset[index]
        corners = sample["rectangles"][0].numpy()
        white = sample["rgb"][0].numpy() > 0.5
        rows, cols = np.nonzero(white)
        assert np.allclose([rows.mean(), cols.mean()], corners.mean(axis=0), atol=1.0)
        moved = type(original)(corners)
        assert angle_difference(blob_axis(rows, cols), moved.angle) < math.radians(3)
        ratio = moved.opening_width / original.opening_width
        assert 1.0 <= ratio <= 1 / 0.6 + 1e-9  # zoom in [0.6, 1] magnifies by 1/zoom
        assert moved.jaw_size / original.jaw_size == pytest.approx(ratio)
        assert sample["depth"].shape == (1, 48, 48)
        assert torch.allclose(sample["depth"], torch.full((1, 48, 48), math.sqrt(3) * 0.4))
        angles.add(round(moved.angle, 6))
    assert len(angles) == len(dataset)  # every sample drew its own rotation


def test_augmentation_is_reproducible_per_epoch(tmp_path):
    source = blob_source(tmp_path)
    make = lambda: CornellTaskDataset(  # noqa: E731
        source, [500], output_size=32, augmentation=Augmentation(), seed=11, with_depth=False
    )
    first, second = make(), make()
    assert torch.equal(first[0]["rgb"], second[0]["rgb"])
    second.set_epoch(1)
    assert not torch.equal(first[0]["rectangles"], second[0]["rectangles"])
    quarter = CornellTaskDataset(
        source, [500], output_size=32, augmentation=Augmentation(quarter_turns=True), seed=2
    )
    angle = type(source.rectangles(500).rectangles[0])(quarter[0]["rectangles"][0].numpy()).angle
    turns = (angle - 0.4) / (math.pi / 2)
    assert turns == pytest.approx(round(turns), abs=1e-6)


def test_experiences_follow_the_written_benchmark(source, tmp_path):
    written = write_benchmark(build_benchmark("width5", source, seed=2), source, tmp_path / "out")
    experiences = benchmark_experiences(source, written, output_size=24, with_depth=False)
    assert [e.name for e in experiences] == [f"width-{i:02d}" for i in range(5)]
    for experience, ids in zip(experiences, WIDTH5_TASKS, strict=True):
        assert sorted(experience.train.image_ids + experience.val.image_ids) == list(ids)
        assert len(experience.val.image_ids) == validation_size(len(ids), 0.75)
    resplit = benchmark_experiences(source, written, train_fraction=0.5, with_depth=False)
    assert [len(e.val.image_ids) for e in resplit] == [2, 2, 2, 1, 1]


def test_only_training_samples_are_repeated(source, tmp_path):
    written = write_benchmark(build_benchmark("width5", source, seed=2), source, tmp_path / "out")
    experiences = benchmark_experiences(
        source, written, output_size=24, with_depth=False, samples_per_image=3
    )
    for experience in experiences:
        assert len(experience.train) == 3 * len(experience.train.image_ids)
        assert len(experience.val) == len(experience.val.image_ids)
    whole = whole_dataset_split(source, 0.8, output_size=24, samples_per_image=3)
    assert (len(whole.train), len(whole.val)) == (33, 3)


def test_a_folder_that_is_not_one_benchmark_is_named(source, tmp_path):
    written = write_benchmark(build_benchmark("width5", source, seed=2), source, tmp_path / "out")
    with pytest.raises(CornellFormatError, match="not a benchmark folder .*RELEASE/benchmarks"):
        benchmark_experiences(source, written.parent)
    (tmp_path / "manifest.json").write_text('{"kind": "cornell-benchmarks", "seed": 0}')
    with pytest.raises(CornellFormatError, match="kind 'cornell-benchmarks', not a cornell-b"):
        benchmark_experiences(source, tmp_path)


def test_whole_dataset_eight_two_split_and_batches(source):
    experience = whole_dataset_split(source, 0.8, seed=1, output_size=24, with_maps=True)
    assert len(experience.val) == 3 and len(experience.train) == 11  # 14 * 0.2 = 2.8 -> 3
    assert not set(experience.val.image_ids) & set(experience.train.image_ids)
    batch = next(iter(DataLoader(experience.train, batch_size=4, collate_fn=collate_samples)))
    assert batch["rgb"].shape == (4, 3, 24, 24)
    assert batch["quality"].shape == (4, 1, 24, 24)
    assert batch["image_id"].tolist() == list(experience.train.image_ids[:4])
    assert len(batch["rectangles"]) == 4


def test_dataset_arguments_are_checked(source):
    with pytest.raises(ValueError, match="output_size"):
        CornellTaskDataset(source, [197], output_size=None, augmentation=Augmentation())
    with pytest.raises(KeyError):
        CornellTaskDataset(source, [9999])
    with pytest.raises(IndexError):
        CornellTaskDataset(source, [197])[1]
    with pytest.raises(ValueError):
        Augmentation(zoom_range=(0.0, 1.0))


def test_a_benchmark_refuses_a_source_with_other_labels(cornell_root, tmp_path):
    import json
    import shutil

    source = open_cornell(cornell_root)
    written = write_benchmark(build_benchmark("object", source, seed=2), source, tmp_path / "out")
    assert len(benchmark_experiences(source, written, with_depth=False)) == 10
    other = Path(shutil.copytree(cornell_root, tmp_path / "other"))
    labels = (other / "z.txt").read_text().replace(" 3 mug ", " 5 mug ")  # same ids, other objects
    (other / "z.txt").write_text(labels)
    with pytest.raises(CornellFormatError, match="is not the source the benchmark .* built from"):
        benchmark_experiences(open_cornell(other), written)
    manifest = json.loads((written / "manifest.json").read_text())
    del manifest["source"]["labels_sha256"]  # a benchmark built before format 1.1.0
    (written / "manifest.json").write_text(json.dumps(manifest))
    assert len(benchmark_experiences(open_cornell(other), written, with_depth=False)) == 10


def test_the_source_check_ignores_line_endings_and_unused_labels(cornell_root, tmp_path):
    import shutil

    source = open_cornell(cornell_root)
    written = write_benchmark(build_benchmark("width5", source, seed=2), source, tmp_path / "out")
    copy = Path(shutil.copytree(cornell_root, tmp_path / "crlf"))
    for path in copy.rglob("pcd*cpos.txt"):
        path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    (copy / "z.txt").unlink()  # Width uses no labels
    assert len(benchmark_experiences(open_cornell(copy), written, with_depth=False)) == 5
    moved = next(copy.rglob("pcd0196cpos.txt"))
    moved.write_text(moved.read_text().replace("1", "2", 1))  # another rectangle
    with pytest.raises(CornellFormatError, match="is not the source"):
        benchmark_experiences(open_cornell(copy), written)


def test_set_epoch_reaches_persistent_dataloader_workers(tmp_path):
    source = blob_source(tmp_path)
    dataset = CornellTaskDataset(
        source, [500], output_size=32, augmentation=Augmentation(), seed=11, with_depth=False
    )
    loader = DataLoader(
        dataset, batch_size=1, num_workers=1, persistent_workers=True, collate_fn=collate_samples
    )
    for epoch in (0, 1):
        dataset.set_epoch(epoch)
        assert torch.equal(next(iter(loader))["rgb"][0], dataset[0]["rgb"])
