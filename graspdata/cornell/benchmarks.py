"""The Cornell continual-learning benchmarks of Auddy et al. 2022 (seed 001).

Four benchmarks partition Cornell's images into tasks learnt one after another:
**Shape** (rectangular, rim, long, round, handle), **Width 5** / **Width 10** (images
binned by the mean of their 5 largest grasp widths into groups of nearly equal size)
and **Object** (the 10 objects with the most images); every task is split 75:25 into
train and validation.

The paper publishes neither code nor task lists, so every rule it leaves open is
chosen here, stated in :class:`Rule` objects with ``reconstruction=True`` and copied
into each benchmark's ``manifest.json``. The output per benchmark is
``OUT/<name>/tasks.parquet`` (one row per image in a task) and ``manifest.json``.
"""

from __future__ import annotations

import math
import tomllib
import zlib
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from fractions import Fraction
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from graspdata import __version__
from graspdata.atomic import atomic_dir, sha256_file, sha256_json, write_json_atomic
from graspdata.cornell.benchmark_manifest import (
    MANIFEST_FORMAT_VERSION,
    MANIFEST_KIND,
    parse_benchmark_manifest,
)
from graspdata.cornell.reader import CornellSource, ObjectLabel, read_rectangles
from graspdata.release.integrity import PARQUET_WRITE, read_parquet
from graspdata.schemas import arrow_schema
from graspdata.stage import StageInputError

BENCHMARK_NAMES = ("shape", "width5", "width10", "object")
SHAPES = ("rectangular", "rim", "long", "round", "handle")
DEFAULT_TRAIN_FRACTION = 0.75
LARGEST_WIDTHS = 5
OBJECT_TASKS = 10
WIDTH_TASKS = {"width5": 5, "width10": 10}
TASK_TABLE = "tasks.parquet"
# Why the Shape and Object benchmarks leave a usable image out (excluded_image_ids keys);
# the reasons every benchmark shares are the source's (an unreadable file, no positive).
NO_LABEL = "no z.txt entry"
UNMAPPED = "category not in shape map"
NOT_SELECTED = "object not selected"
OWN_EXCLUSIONS = {"shape": (NO_LABEL, UNMAPPED), "object": (NO_LABEL, NOT_SELECTED)}
MANIFEST = "manifest.json"
# Every manifest names its kind and format version the same way (graspdata.release.kinds).

# The task table's columns, from its published contract (schemas/cornell-tasks.schema.json).
TASK_TABLE_SCHEMA = arrow_schema("cornell-tasks")


class BenchmarkError(StageInputError):
    """A benchmark that cannot be built from the data at hand."""


@dataclass(frozen=True)
class Rule:
    """One rule of a benchmark; ``reconstruction`` marks rules the paper leaves open."""

    name: str
    text: str
    reconstruction: bool

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "text": self.text, "reconstruction": self.reconstruction}


@dataclass(frozen=True)
class Task:
    """One task: its position in the stream, its name and its images."""

    index: int
    name: str
    image_ids: tuple[int, ...]
    details: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Benchmark:
    """Tasks in stream order, the rules that made them and what was left out and why."""

    name: str
    tasks: tuple[Task, ...]
    rules: tuple[Rule, ...]
    excluded: Mapping[str, tuple[int, ...]] = field(default_factory=dict)
    notes: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class TaskSplit:
    """Train and validation image ids of one task (each ascending)."""

    train: tuple[int, ...]
    val: tuple[int, ...]


@dataclass(frozen=True)
class SplitBenchmark:
    """A benchmark with its seeded per-task train/validation split."""

    benchmark: Benchmark
    splits: tuple[TaskSplit, ...]
    seed: int
    train_fraction: float


@dataclass(frozen=True)
class ImageRecord:
    """What the benchmarks need of an image: positive opening widths and its label."""

    image_id: int
    opening_widths: tuple[float, ...]
    label: ObjectLabel | None
    # (reason, detail) when its files cannot be read (``CornellSource.file_problem``)
    file_problem: tuple[str, str] | None = None


# --- train / validation split ---------------------------------------------------------

SPLIT_RULE_TEXT = (
    "per task of n images, n_val = floor(n * (1 - train_fraction) + 1/2) (exact decimal "
    "arithmetic, halves round up: at train_fraction 0.75 every task of 2+ images has a "
    "validation image), "
    "n_train = n - n_val; the validation images are the first n_val of a permutation of "
    "the task's ascending image ids by numpy.random.default_rng(SeedSequence([seed, "
    "crc32(benchmark name), task index]))"
)


def validation_size(n_images: int, train_fraction: float) -> int:
    """Validation images of a task: ``n (1 - f)`` rounded half up, computed exactly."""
    if not 0.0 < train_fraction <= 1.0:
        raise ValueError(f"train fraction must be in (0, 1], got {train_fraction}")
    exact = n_images * (1 - Fraction(str(train_fraction)))
    return math.floor(exact + Fraction(1, 2))


def split_seed(seed: int, name: str, task_index: int) -> np.random.SeedSequence:
    """Independent stream per (seed, benchmark, task) so tasks never share draws."""
    return np.random.SeedSequence([seed, zlib.crc32(name.encode()), task_index])


def split_ids(
    image_ids: Iterable[int], train_fraction: float, seed: np.random.SeedSequence
) -> TaskSplit:
    """Seeded train/validation split of a set of image ids (see ``SPLIT_RULE_TEXT``)."""
    ordered = np.array(sorted(image_ids), dtype=np.int64)
    n_val = validation_size(len(ordered), train_fraction)
    permuted = np.random.default_rng(seed).permutation(ordered)
    val = sorted(int(i) for i in permuted[:n_val])
    train = sorted(int(i) for i in permuted[n_val:])
    return TaskSplit(tuple(train), tuple(val))


def split_benchmark(
    benchmark: Benchmark, seed: int, train_fraction: float = DEFAULT_TRAIN_FRACTION
) -> SplitBenchmark:
    """Split every task of ``benchmark`` independently and reproducibly."""
    splits = tuple(
        split_ids(task.image_ids, train_fraction, split_seed(seed, benchmark.name, task.index))
        for task in benchmark.tasks
    )
    return SplitBenchmark(benchmark, splits, seed, train_fraction)


# --- per-image facts ------------------------------------------------------------------


def collect_images(source: CornellSource) -> list[ImageRecord]:
    """Opening widths of the positive rectangles, the label and the file check of every image."""
    return [
        ImageRecord(
            image_id,
            tuple(r.opening_width for r in source.rectangles(image_id).rectangles),
            source.label(image_id),
            source.file_problem(image_id),
        )
        for image_id in source.image_ids
    ]


def mean_of_largest(values: Sequence[float], count: int = LARGEST_WIDTHS) -> float | None:
    """Mean of the ``count`` largest values (all of them if fewer); ``None`` if empty."""
    if not values:
        return None
    return float(np.mean(sorted(values, reverse=True)[:count]))


def equal_group_sizes(n_items: int, n_groups: int) -> list[int]:
    """Sizes differing by at most one that sum to ``n_items``; larger groups first."""
    base, extra = divmod(n_items, n_groups)
    return [base + 1 if index < extra else base for index in range(n_groups)]


# --- Width ----------------------------------------------------------------------------

GRASP_WIDTH_RULE = Rule(
    "grasp_width",
    "a grasp's width is its opening width |p1 - p0| in pixels (GG-CNN 'length', the "
    "width the network regresses), from the positive rectangles only, corners rounded "
    "to whole pixels as GG-CNN's loader does",
    reconstruction=True,
)


def width_benchmark(images: Sequence[ImageRecord], n_tasks: int, name: str) -> Benchmark:
    """Images ordered by mean of their largest widths, cut into near-equal groups."""
    scored = []
    for image in images:
        score = mean_of_largest(image.opening_widths)
        if score is not None:  # build_benchmark leaves images without positives out
            scored.append((score, image.image_id))
    if len(scored) < n_tasks:
        raise BenchmarkError(
            f"{name}: {len(scored)} images with positive rectangles, need >= {n_tasks}"
        )
    scored.sort()
    tasks, start = [], 0
    for index, size in enumerate(equal_group_sizes(len(scored), n_tasks)):
        group = scored[start : start + size]
        start += size
        tasks.append(
            Task(
                index,
                f"width-{index:02d}",
                tuple(sorted(image_id for _, image_id in group)),
                {"min_mean_width_px": group[0][0], "max_mean_width_px": group[-1][0]},
            )
        )
    rules = (
        GRASP_WIDTH_RULE,
        Rule(
            "image_score",
            f"per image, the mean of its {LARGEST_WIDTHS} largest grasp widths (all of them "
            f"if it has fewer than {LARGEST_WIDTHS}); images without a positive rectangle "
            "are left out",
            reconstruction=True,
        ),
        Rule(
            "binning",
            f"images sorted by score ascending (ties by image id) and cut into {n_tasks} "
            "contiguous groups whose sizes differ by at most one, the larger groups first; "
            "task order narrow -> wide",
            reconstruction=True,
        ),
    )
    return Benchmark(name, tuple(tasks), rules, {})


# --- Object ---------------------------------------------------------------------------


def object_benchmark(
    images: Sequence[ImageRecord], n_tasks: int = OBJECT_TASKS, name: str = "object"
) -> Benchmark:
    """One task per object for the ``n_tasks`` objects with the most images."""
    by_object: dict[int, list[ImageRecord]] = defaultdict(list)
    unlabelled = []
    for image in images:
        if image.label is None:
            unlabelled.append(image.image_id)
        else:
            by_object[image.label.object_id].append(image)
    if not by_object:
        raise BenchmarkError(f"{name}: no image has a z.txt entry")
    ranked = sorted(by_object, key=lambda object_id: (-len(by_object[object_id]), object_id))
    chosen = ranked[:n_tasks]
    tasks = tuple(
        Task(
            index,
            f"object-{object_id}",
            tuple(sorted(image.image_id for image in by_object[object_id])),
            {
                "object_id": object_id,
                "categories": sorted({image.label.category for image in by_object[object_id]}),
            },
        )
        for index, object_id in enumerate(chosen)
    )
    rules = (
        Rule("object_identity", "objects are the object ids of z.txt", reconstruction=True),
        Rule(
            "selection",
            f"the {n_tasks} object ids with the most images; ties broken by the smaller id",
            reconstruction=True,
        ),
        Rule(
            "order",
            "tasks in descending image count, ties by the smaller object id",
            reconstruction=True,
        ),
    )
    not_chosen = tuple(sorted(i.image_id for o in ranked[n_tasks:] for i in by_object[o]))
    excluded = {NO_LABEL: tuple(unlabelled), NOT_SELECTED: not_chosen}
    notes = {"objects_available": len(ranked)}
    if len(ranked) < n_tasks:
        notes["fewer_objects_than_tasks"] = f"only {len(ranked)} objects; {n_tasks} wanted"
    return Benchmark(name, tasks, rules, _non_empty(excluded), notes)


# --- Shape ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ShapeMap:
    """Category -> shape, from the shipped file, possibly overridden by the user's."""

    categories: Mapping[str, str]
    sources: tuple[Mapping[str, str], ...]

    def shape_of(self, category: str) -> str | None:
        """The shape of a category, ``None`` if the map does not say (never a guess)."""
        return self.categories.get(normalise_category(category))


def normalise_category(name: str) -> str:
    """Compare categories case-blind, with ``-``, ``_`` and spaces treated alike."""
    return "_".join(name.strip().lower().replace("-", " ").replace("_", " ").split())


def shipped_shape_map_path() -> Path:
    """The reviewable category -> shape file shipped with graspdata."""
    return Path(str(resources.files("graspdata.cornell").joinpath("shape_map.toml")))


def read_shape_map_file(path: Path) -> tuple[dict[str, str], bool]:
    """Parse a shape-map TOML file: ``[categories]`` table and optional ``replace``.

    Unknown shapes, unknown keys and two spellings of one category with different
    shapes are errors naming the file.
    """
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise BenchmarkError(f"{path}: cannot read shape map ({error})") from None
    unknown = sorted(set(document) - {"replace", "categories"})
    if unknown:
        raise BenchmarkError(f"{path}: unknown keys {unknown} (expected 'categories', 'replace')")
    replace = document.get("replace", False)
    table = document.get("categories", {})
    if not isinstance(replace, bool) or not isinstance(table, dict):
        raise BenchmarkError(f"{path}: 'replace' must be true/false and 'categories' a table")
    mapping: dict[str, str] = {}
    for category, shape in table.items():
        if shape not in SHAPES:
            raise BenchmarkError(f"{path}: categories.{category}: {shape!r} not one of {SHAPES}")
        key = normalise_category(category)
        if mapping.setdefault(key, shape) != shape:
            raise BenchmarkError(f"{path}: categories.{category}: conflicts with another spelling")
    return mapping, replace


def load_shape_map(override: Path | None = None) -> ShapeMap:
    """The shipped map, with ``override``'s entries on top (or instead, if it says
    ``replace = true``)."""
    shipped = shipped_shape_map_path()
    mapping, _ = read_shape_map_file(shipped)
    # the shipped map is named by its place in the package, not this install's path, so
    # the same benchmark gives the same manifest bytes wherever graspdata is installed
    named = "graspdata/cornell/shape_map.toml"
    sources = [{"path": named, "sha256": sha256_file(shipped), "role": "shipped"}]
    if override is not None:
        user, replace = read_shape_map_file(override)
        mapping = user if replace else {**mapping, **user}
        role = "replaces shipped" if replace else "overrides shipped"
        sources.append({"path": str(override), "sha256": sha256_file(override), "role": role})
    return ShapeMap(dict(sorted(mapping.items())), tuple(sources))


def recorded_shape_map(sources: Sequence[Mapping[str, Any]]) -> ShapeMap | None:
    """The shape map a Shape benchmark's manifest names (``notes.shape_map``), when every file
    it lists is here with the sha256 it recorded: the shipped map (by its place in the package)
    and an override at its path. None when one is not (another graspdata's shipped map, an
    override left on another machine): the benchmark's map cannot be had."""
    mapping: dict[str, str] = {}
    for source in sources:
        shipped = source.get("role") == "shipped"
        path = shipped_shape_map_path() if shipped else Path(str(source.get("path")))
        if not path.is_file() or sha256_file(path) != source.get("sha256"):
            return None
        entries, replaces = read_shape_map_file(path)
        mapping = entries if shipped or replaces else {**mapping, **entries}
    return ShapeMap(dict(sorted(mapping.items())), tuple(sources)) if sources else None


def shape_benchmark(
    images: Sequence[ImageRecord], shape_map: ShapeMap, name: str = "shape"
) -> Benchmark:
    """One task per shape in the paper's order; unmapped categories are reported."""
    members: dict[str, list[int]] = {shape: [] for shape in SHAPES}
    unlabelled, unmapped = [], defaultdict(list)
    for image in images:
        if image.label is None:
            unlabelled.append(image.image_id)
            continue
        shape = shape_map.shape_of(image.label.category)
        if shape is None:
            unmapped[image.label.category].append(image.image_id)
        else:
            members[shape].append(image.image_id)
    tasks = tuple(
        Task(index, shape, tuple(sorted(members[shape])), {"shape": shape})
        for index, shape in enumerate(SHAPES)
    )
    rules = (
        Rule(
            "membership",
            "an image's task is the shape its z.txt category maps to in the shape map file(s) "
            "listed under notes.shape_map (the paper partitioned images by hand; its "
            "assignment is unpublished); categories the map lacks are left out and listed",
            reconstruction=True,
        ),
        Rule("order", "tasks in the paper's listing order: " + ", ".join(SHAPES), True),
    )
    notes: dict[str, Any] = {
        "shape_map": list(shape_map.sources),
        "unmapped_categories": {c: len(ids) for c, ids in sorted(unmapped.items())},
    }
    empty = [task.name for task in tasks if not task.image_ids]
    if empty:  # a small object set lacks some shapes; warned, and named in the manifest
        notes["empty_tasks"] = empty
    excluded = {
        NO_LABEL: tuple(unlabelled),
        UNMAPPED: tuple(sorted(i for ids in unmapped.values() for i in ids)),
    }
    return Benchmark(name, tasks, rules, _non_empty(excluded), notes)


def _non_empty(groups: Mapping[str, tuple[int, ...]]) -> dict[str, tuple[int, ...]]:
    return {reason: ids for reason, ids in groups.items() if ids}


# --- building -------------------------------------------------------------------------


def build_benchmark(
    name: str,
    source: CornellSource,
    seed: int,
    shape_map: ShapeMap | None = None,
    train_fraction: float = DEFAULT_TRAIN_FRACTION,
    images: Sequence[ImageRecord] | None = None,
) -> SplitBenchmark:
    """Build and split one named benchmark; Shape and Object need ``z.txt``.

    Raises :class:`graspdata.cornell.reader.MissingLabelsError` when they lack it.
    """
    if name not in BENCHMARK_NAMES:
        raise BenchmarkError(f"unknown benchmark {name!r}; choose from {BENCHMARK_NAMES}")
    if name in ("shape", "object"):
        source.require_labels(f"the {name} benchmark")
    images = collect_images(source) if images is None else images
    usable, unusable, problems = _usable_images(images)
    if name in WIDTH_TASKS:
        benchmark = width_benchmark(usable, WIDTH_TASKS[name], name)
    elif name == "object":
        benchmark = object_benchmark(usable, OBJECT_TASKS, name)
    else:
        benchmark = shape_benchmark(usable, shape_map or load_shape_map(), name)
    if unusable:
        notes = {**benchmark.notes, **({"unreadable_files": problems} if problems else {})}
        excluded = {**unusable, **benchmark.excluded}
        benchmark = replace(benchmark, excluded=excluded, notes=notes)
    return split_benchmark(benchmark, seed, train_fraction)


def _usable_images(
    images: Sequence[ImageRecord],
) -> tuple[list[ImageRecord], dict[str, tuple[int, ...]], dict[str, str]]:
    """Images every benchmark may use; the others by reason; each unreadable file's problem.

    An image whose files cannot be read would fail mid-training, and one without a
    positive rectangle has an all-zero quality map that fails every rectangle metric: no
    benchmark keeps either.
    """
    usable, unusable, problems = [], defaultdict(list), {}
    for image in images:
        if image.file_problem is not None:
            reason, detail = image.file_problem
            unusable[reason].append(image.image_id)
            problems[f"{image.image_id:04d}"] = detail
        elif not image.opening_widths:
            unusable["no positive rectangle"].append(image.image_id)
        else:
            usable.append(image)
    return usable, {reason: tuple(ids) for reason, ids in sorted(unusable.items())}, problems


# --- writing --------------------------------------------------------------------------


def task_table(result: SplitBenchmark, source: CornellSource) -> pa.Table:
    """One row per image in a task, ordered by task, split (train first), image id."""
    rows: dict[str, list[Any]] = {name: [] for name in TASK_TABLE_SCHEMA.names}
    for task, split in zip(result.benchmark.tasks, result.splits, strict=True):
        for split_name, ids in (("train", split.train), ("val", split.val)):
            for image_id in ids:
                label = source.label(image_id)
                rows["image_id"].append(image_id)
                rows["object_id"].append(None if label is None else label.object_id)
                rows["category"].append(None if label is None else label.category)
                rows["task"].append(task.name)
                rows["task_index"].append(task.index)
                rows["split"].append(split_name)
    return pa.table(rows, schema=TASK_TABLE_SCHEMA)


def manifest(
    result: SplitBenchmark, source: CornellSource, source_label: str | None = None
) -> dict[str, Any]:
    """Everything needed to review or reproduce a benchmark, without timestamps.

    ``source_label`` names the source instead of its absolute path (and the label file
    relative to it), so the same data gives the same bytes wherever it lies.
    """
    benchmark = result.benchmark
    rules = [*benchmark.rules, Rule("split", SPLIT_RULE_TEXT, reconstruction=True)]
    tasks = [
        {
            "index": task.index,
            "name": task.name,
            "n_images": len(task.image_ids),
            "n_train": len(split.train),
            "n_val": len(split.val),
            **task.details,
        }
        for task, split in zip(benchmark.tasks, result.splits, strict=True)
    ]
    skipped = {i: source.rectangles(i).skipped_nan for i in source.image_ids}
    return {
        "kind": MANIFEST_KIND,
        "format_version": MANIFEST_FORMAT_VERSION,
        "benchmark": benchmark.name,
        "seed": result.seed,
        "train_fraction": result.train_fraction,
        "task_order": [task.name for task in benchmark.tasks],
        "tasks": tasks,
        "counts": {
            "images_in_source": len(source.image_ids),
            "images_in_tasks": sum(t["n_images"] for t in tasks),
            "train": sum(t["n_train"] for t in tasks),
            "val": sum(t["n_val"] for t in tasks),
            "excluded": {reason: len(ids) for reason, ids in benchmark.excluded.items()},
        },
        "excluded_image_ids": {r: list(ids) for r, ids in benchmark.excluded.items()},
        "rules": [rule.to_json() for rule in rules],
        "reconstructions": [rule.name for rule in rules if rule.reconstruction],
        "notes": dict(benchmark.notes),
        "source": {
            "root": str(source.root) if source_label is None else source_label,
            "label_file": _label_file(source, source_label),
            "round_to_pixels": source.round_to_pixels,
            "nan_rectangles_skipped": sum(skipped.values()),
            "images_with_nan_rectangles": sorted(i for i, n in skipped.items() if n),
            "labels_sha256": labels_sha256(source, _task_images(result), benchmark.name),
        },
        "graspdata_version": __version__,
    }


def _task_images(result: SplitBenchmark) -> list[int]:
    return sorted({image_id for task in result.benchmark.tasks for image_id in task.image_ids})


def labels_sha256(source: CornellSource, image_ids: Sequence[int], benchmark: str) -> str:
    """What a benchmark's tasks hold of its source, hashed: for each image, in id order, its
    id, its positive rectangles (the file's exact corners, NaN ones counted) and, for the
    benchmarks that use them (Shape, Object), its ``z.txt`` object and category.

    Parsed values, not bytes, so line endings and the reader's rounding do not matter. A
    benchmark read with another source (other data behind the same image ids) is refused:
    ``graspdata.cornell.stream.benchmark_experiences`` recomputes it.
    """
    uses_labels = benchmark in ("shape", "object")
    entries = []
    for image_id in image_ids:
        positives = read_rectangles(source.files(image_id).positives, round_to_pixels=False)
        entry: list[Any] = [
            image_id,
            [rectangle.points.tolist() for rectangle in positives.rectangles],
            positives.skipped_nan,
        ]
        if uses_labels:
            label = source.label(image_id)
            entry += [None, None] if label is None else [label.object_id, label.category]
        entries.append(entry)
    return sha256_json(entries)


def _label_file(source: CornellSource, source_label: str | None) -> str | None:
    if source.label_file is None:
        return None
    label = Path(source.label_file)
    if source_label is None or not label.is_relative_to(source.root):
        return str(label)
    return label.relative_to(source.root).as_posix()


def write_benchmark(
    result: SplitBenchmark, source: CornellSource, out_root: Path, source_label: str | None = None
) -> Path:
    """Write ``out_root/<name>/tasks.parquet`` and ``manifest.json``; all or nothing."""
    target = Path(out_root) / result.benchmark.name
    facts = manifest(result, source, source_label)
    _, problems = parse_benchmark_manifest(facts)
    if problems:  # a bug here, not bad input: never write a manifest readers refuse
        raise BenchmarkError(f"{target}: the manifest breaks its model: {problems[0]}")
    with atomic_dir(target) as staging:
        pq.write_table(task_table(result, source), staging / TASK_TABLE, **PARQUET_WRITE)
        write_json_atomic(staging / MANIFEST, facts)
    return target


def read_task_table(benchmark_dir: Path) -> pa.Table:
    """The task table of a written benchmark, checked against the expected schema."""
    path = Path(benchmark_dir) / TASK_TABLE
    if not path.is_file():
        raise BenchmarkError(f"{path}: no task table (run 'graspdata cornell build' first)")
    try:
        table = read_parquet(path)
    except (pa.ArrowException, OSError) as error:
        raise BenchmarkError(f"{path}: not a readable Parquet table ({error})") from None
    if not table.schema.equals(TASK_TABLE_SCHEMA, check_metadata=False):
        raise BenchmarkError(f"{path}: schema {table.schema} is not a Cornell task table")
    return table


def task_image_ids(table: pa.Table, split: str | None = None) -> dict[int, list[int]]:
    """Task index -> image ids (ascending) of a task table, optionally of one split."""
    tasks: dict[int, list[int]] = defaultdict(list)
    for row in table.to_pylist():
        if split is None or row["split"] == split:
            tasks[row["task_index"]].append(row["image_id"])
    return {index: sorted(ids) for index, ids in sorted(tasks.items())}
