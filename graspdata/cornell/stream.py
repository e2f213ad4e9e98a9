"""Cornell benchmark tasks as ordered experiences of torch map-style datasets.

Each task of a built benchmark becomes an :class:`Experience` with a train and a
validation :class:`CornellTaskDataset`. A sample is a dict of tensors (RGB, depth, the
rectangles moved into the sample's frame and, on request, GG-CNN's quality / angle /
width maps). Training samples can be augmented as in seed 003 - random rotation, scale
and crop, applied to the image and its rectangles through one affine map - and one
image can yield several augmented samples (seed 003 turns 1035 images into about
51,000 samples, i.e. ``samples_per_image`` of about 50).

Augmentation is reproducible: sample ``i`` of epoch ``e`` draws from
``SeedSequence([seed, e, task index, i])``, whatever the worker or the order of access.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy import ndimage
from torch.utils.data import Dataset

from graspdata.cornell.benchmarks import (
    MANIFEST,
    labels_sha256,
    read_task_table,
    split_ids,
    split_seed,
    task_image_ids,
)
from graspdata.cornell.reader import CornellFormatError, CornellSource
from graspdata.cornell.rectangles import (
    DEFAULT_MAX_WIDTH_PX,
    GraspRectangle,
    draw_grasp_maps,
    rotation_matrix,
    stack_points,
)
from graspdata.stream.shared_epoch import SharedEpoch, SharedEpochDataset

DEFAULT_OUTPUT_SIZE = 300  # GG-CNN's crop; GR-ConvNet uses 224


@dataclass(frozen=True)
class Augmentation:
    """Seed 003's augmentation: random rotation, scale and crop.

    ``zoom`` is the fraction of the window taken from the source before it is resized
    to the output (GG-CNN's convention: 0.5 magnifies twice). The crop centre is the
    mean of the positive rectangles' corners, moved by up to ``max_shift_px``.
    """

    max_rotation: float = math.pi
    quarter_turns: bool = False  # GG-CNN draws from {0, pi/2, pi, 3pi/2} instead
    zoom_range: tuple[float, float] = (0.5, 1.0)
    max_shift_px: float = 50.0

    def __post_init__(self) -> None:
        low, high = self.zoom_range
        if not 0.0 < low <= high:
            raise ValueError(f"zoom range must satisfy 0 < low <= high, got {self.zoom_range}")
        if self.max_rotation < 0 or self.max_shift_px < 0:
            raise ValueError("max_rotation and max_shift_px must be non-negative")

    def draw(self, rng: np.random.Generator) -> tuple[float, float, np.ndarray]:
        """Rotation (rad), zoom and crop-centre shift ``(row, col)`` of one sample."""
        if self.quarter_turns:
            angle = float(rng.integers(4)) * math.pi / 2
        else:
            angle = float(rng.uniform(-self.max_rotation, self.max_rotation))
        zoom = float(rng.uniform(*self.zoom_range))
        shift = rng.uniform(-self.max_shift_px, self.max_shift_px, size=2)
        return angle, zoom, shift


@dataclass(frozen=True)
class SampleGeometry:
    """The affine map ``q = matrix @ p + offset`` from source to output ``(row, col)``."""

    matrix: np.ndarray
    offset: np.ndarray
    output_shape: tuple[int, int]

    def warp_image(self, image: np.ndarray) -> np.ndarray:
        """Resample a ``(rows, cols)`` or ``(rows, cols, channels)`` image (bilinear)."""
        inverse = np.linalg.inv(self.matrix)
        source_offset = -inverse @ self.offset
        channels = image[..., None] if image.ndim == 2 else image
        warped = [
            ndimage.affine_transform(
                channels[..., c].astype(np.float32),
                inverse,
                offset=source_offset,
                output_shape=self.output_shape,
                order=1,
                mode="reflect",
            )
            for c in range(channels.shape[-1])
        ]
        result = np.stack(warped, axis=-1)
        return result[..., 0] if image.ndim == 2 else result

    def warp_rectangles(self, rectangles: Sequence[GraspRectangle]) -> list[GraspRectangle]:
        """The same map applied to rectangle corners, so labels follow the pixels."""
        return [rectangle.transformed(self.matrix, self.offset) for rectangle in rectangles]


def crop_center(rectangles: Sequence[GraspRectangle], image_shape: tuple[int, int]) -> np.ndarray:
    """GG-CNN's crop centre: the mean of all rectangle corners, as whole pixels."""
    if not rectangles:
        return np.array(image_shape, dtype=float) // 2
    return np.floor(stack_points(rectangles).reshape(-1, 2).mean(axis=0).astype(np.float64))


def sample_geometry(
    rectangles: Sequence[GraspRectangle],
    image_shape: tuple[int, int],
    output_size: int,
    augmentation: Augmentation | None = None,
    rng: np.random.Generator | None = None,
) -> SampleGeometry:
    """Crop ``output_size`` pixels around the rectangles, augmented if asked.

    Without augmentation this is GG-CNN's validation crop: a whole-pixel window,
    centred on the rectangles and kept inside the image.
    """
    angle, zoom, shift = 0.0, 1.0, np.zeros(2)
    if augmentation is not None:
        angle, zoom, shift = augmentation.draw(rng or np.random.default_rng())
    half_window = output_size * zoom / 2
    center = crop_center(rectangles, image_shape) + np.round(shift)
    for axis, size in enumerate(image_shape):
        low, high = half_window, size - half_window
        center[axis] = size // 2 if low > high else min(max(center[axis], low), high)
    matrix = rotation_matrix(angle) / zoom
    offset = np.full(2, float(output_size // 2)) - matrix @ center
    return SampleGeometry(matrix, offset, (output_size, output_size))


class CornellTaskDataset(SharedEpochDataset, Dataset):
    """The images of one task (one split) as a map-style dataset of sample dicts.

    Keys: ``rgb`` (3, S, S) float in [0, 1]; ``depth`` (1, S, S) metres;
    ``rectangles`` (N, 4, 2) ``(row, col)`` in the sample frame; ``image_id``,
    ``task_index``, ``task``, ``sample_index``; with ``with_maps`` also ``quality``,
    ``angle``, ``cos2``, ``sin2`` and ``width`` (opening / ``max_width_px``, clipped),
    each (1, S, S); with ``with_negatives`` also ``negatives``. ``output_size=None``
    keeps the full image (no crop, no augmentation).
    """

    def __init__(
        self,
        source: CornellSource,
        image_ids: Sequence[int],
        *,
        task_index: int = 0,
        task_name: str = "",
        output_size: int | None = DEFAULT_OUTPUT_SIZE,
        augmentation: Augmentation | None = None,
        samples_per_image: int = 1,
        seed: int = 0,
        with_depth: bool = True,
        with_maps: bool = False,
        with_negatives: bool = False,
        fill_depth: bool = True,
        cache_depth: bool = True,
        max_width_px: float = DEFAULT_MAX_WIDTH_PX,
    ) -> None:
        if augmentation is not None and output_size is None:
            raise ValueError("augmentation needs an output_size to crop to")
        if samples_per_image < 1:
            raise ValueError(f"samples_per_image must be >= 1, got {samples_per_image}")
        unknown = sorted(set(image_ids) - set(source.image_ids))
        if unknown:
            raise KeyError(f"images {unknown} are not in {source.root}")
        self.source = source
        self.image_ids = tuple(image_ids)
        self.task_index = task_index
        self.task_name = task_name
        self.output_size = output_size
        self.augmentation = augmentation
        self.samples_per_image = samples_per_image
        self.seed = seed
        self._epoch = SharedEpoch(0)
        self.with_depth = with_depth
        self.with_maps = with_maps
        self.with_negatives = with_negatives
        self.fill_depth = fill_depth
        self.max_width_px = max_width_px
        self._depth_cache: dict[int, np.ndarray] | None = {} if cache_depth else None

    def __len__(self) -> int:
        return len(self.image_ids) * self.samples_per_image

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < len(self):
            raise IndexError(f"sample {index} of a dataset of {len(self)}")
        image_id = self.image_ids[index // self.samples_per_image]
        positives = list(self.source.rectangles(image_id).rectangles)
        geometry = self._geometry(index, image_id, positives)
        sample: dict[str, Any] = {
            "image_id": image_id,
            "task_index": self.task_index,
            "task": self.task_name,
            "sample_index": index,
        }
        rgb = self._warp(geometry, self.source.rgb(image_id).astype(np.float32) / 255.0)
        sample["rgb"] = torch.from_numpy(np.ascontiguousarray(rgb.transpose(2, 0, 1)))
        if self.with_depth:
            depth = self._warp(geometry, self._depth(image_id))
            sample["depth"] = torch.from_numpy(np.ascontiguousarray(depth[None]))
        moved = positives if geometry is None else geometry.warp_rectangles(positives)
        sample["rectangles"] = torch.from_numpy(stack_points(moved))
        if self.with_negatives:
            negatives = list(self.source.rectangles(image_id, negatives=True).rectangles)
            moved_neg = negatives if geometry is None else geometry.warp_rectangles(negatives)
            sample["negatives"] = torch.from_numpy(stack_points(moved_neg))
        if self.with_maps:
            sample.update(self._maps(moved, tuple(rgb.shape[:2])))
        return sample

    def _geometry(
        self, index: int, image_id: int, positives: list[GraspRectangle]
    ) -> SampleGeometry | None:
        if self.output_size is None:
            return None
        rng = np.random.default_rng([self.seed, self.epoch, self.task_index, index])
        shape = self.source.image_shape(image_id)
        return sample_geometry(positives, shape, self.output_size, self.augmentation, rng)

    @staticmethod
    def _warp(geometry: SampleGeometry | None, image: np.ndarray) -> np.ndarray:
        return image if geometry is None else geometry.warp_image(image)

    def _depth(self, image_id: int) -> np.ndarray:
        if self._depth_cache is not None and image_id in self._depth_cache:
            return self._depth_cache[image_id]
        depth = self.source.depth(image_id, fill_missing=self.fill_depth)
        if self._depth_cache is not None:
            self._depth_cache[image_id] = depth
        return depth

    def _maps(
        self, rectangles: Sequence[GraspRectangle], shape: tuple[int, int]
    ) -> dict[str, torch.Tensor]:
        maps = draw_grasp_maps(rectangles, shape)
        targets = maps.training_targets(self.max_width_px)
        targets["angle"] = maps.angle
        return {
            key: torch.from_numpy(np.ascontiguousarray(value[None]))
            for key, value in targets.items()
        }


def collate_samples(batch: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Stack equal-shaped tensors; keep rectangles (different counts) and names as lists."""
    collated: dict[str, Any] = {}
    for key in batch[0]:
        values = [sample[key] for sample in batch]
        if key in ("rectangles", "negatives", "task"):
            collated[key] = values
        elif isinstance(values[0], torch.Tensor):
            collated[key] = torch.stack(values)
        else:
            collated[key] = torch.tensor(values)
    return collated


@dataclass(frozen=True)
class Experience:
    """One task of a benchmark, in stream order, with its train and validation data."""

    index: int
    name: str
    train: CornellTaskDataset
    val: CornellTaskDataset


def benchmark_experiences(
    source: CornellSource,
    benchmark_dir: Path,
    *,
    augmentation: Augmentation | None = None,
    train_fraction: float | None = None,
    seed: int | None = None,
    **dataset_options: Any,
) -> list[Experience]:
    """The tasks of a built benchmark (``OUT/<name>``) as ordered experiences.

    The stored 75:25 split is used unless ``train_fraction`` asks for another one
    (e.g. seed 003's 0.8), which re-splits each task with the same rule. Only the
    training datasets are augmented and repeated (``samples_per_image``): each
    validation image is one unaugmented sample. ``seed`` defaults to the benchmark's.
    """
    info = _benchmark_manifest(Path(benchmark_dir))
    seed = info["seed"] if seed is None else seed
    table = read_task_table(benchmark_dir)
    members = {"train": task_image_ids(table, "train"), "val": task_image_ids(table, "val")}
    _check_source(source, benchmark_dir, info, table)
    experiences = []
    for task in info["tasks"]:
        index, name = task["index"], task["name"]
        train_ids = members["train"].get(index, [])
        val_ids = members["val"].get(index, [])
        if train_fraction is not None:
            resplit = split_ids(
                [*train_ids, *val_ids], train_fraction, split_seed(seed, info["benchmark"], index)
            )
            train_ids, val_ids = list(resplit.train), list(resplit.val)
        experiences.append(
            _experience(
                source, index, name, train_ids, val_ids, seed, augmentation, dataset_options
            )
        )
    return experiences


def _check_source(
    source: CornellSource, benchmark_dir: Path, info: dict[str, Any], table: Any
) -> None:
    """The source holds the images and labels the benchmark was built from."""
    expected = (info.get("source") or {}).get("labels_sha256")
    image_ids = sorted(set(table.column("image_id").to_pylist()))
    missing = sorted(set(image_ids) - set(source.image_ids))
    if missing:
        raise CornellFormatError(
            f"{source.root} lacks images {missing[:5]} of the benchmark {benchmark_dir}"
        )
    if expected is not None and labels_sha256(source, image_ids, info["benchmark"]) != expected:
        built_from = (info.get("source") or {}).get("root")
        raise CornellFormatError(
            f"{source.root} is not the source the benchmark {benchmark_dir} was built from: "
            f"its labels or rectangles of the same image ids differ (built from {built_from})"
        )


def _benchmark_manifest(benchmark_dir: Path) -> dict[str, Any]:
    """A benchmark folder's manifest; a clear error for a release root or another folder."""
    path = benchmark_dir / MANIFEST
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CornellFormatError(
            f"{benchmark_dir}: not a benchmark folder (no {MANIFEST}); pass one benchmark "
            "of a build or release, e.g. RELEASE/benchmarks/shape"
        ) from None
    except ValueError as error:
        raise CornellFormatError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(info, dict) or info.get("kind") != "cornell-benchmark":
        kind = info.get("kind") if isinstance(info, dict) else None
        raise CornellFormatError(
            f"{path}: kind {kind!r}, not a cornell-benchmark manifest; pass one benchmark "
            "of a build or release, e.g. RELEASE/benchmarks/shape"
        )
    return info


def _experience(
    source: CornellSource,
    index: int,
    name: str,
    train_ids: Sequence[int],
    val_ids: Sequence[int],
    seed: int,
    augmentation: Augmentation | None,
    dataset_options: dict[str, Any],
) -> Experience:
    """Train augmented and repeated as asked; validation one plain sample per image."""
    common = {"task_index": index, "task_name": name, "seed": seed, **dataset_options}
    validation = {**common, "samples_per_image": 1}
    return Experience(
        index,
        name,
        CornellTaskDataset(source, train_ids, augmentation=augmentation, **common),
        CornellTaskDataset(source, val_ids, **validation),
    )


def whole_dataset_split(
    source: CornellSource,
    train_fraction: float = 0.8,
    seed: int = 0,
    *,
    augmentation: Augmentation | None = None,
    **dataset_options: Any,
) -> Experience:
    """All images as one experience split ``train_fraction`` : rest (seed 003: 8:2)."""
    split = split_ids(source.image_ids, train_fraction, split_seed(seed, "all", 0))
    return _experience(
        source, 0, "all", split.train, split.val, seed, augmentation, dataset_options
    )
