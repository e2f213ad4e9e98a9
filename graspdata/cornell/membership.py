"""Which images a Cornell release's tasks hold, and of how many source images.

The release holds no images, but enough to hold each task to its partition rule
(:mod:`graspdata.cornell.benchmarks`): every task table row carries its image's ``z.txt``
label, and a Width benchmark's tasks hold every image a benchmark can use (all but those
left out for the source's reasons: unreadable files, no positive rectangle). So:

- ``task-membership``: an image has one label in every table; a Shape task holds images
  of its shape's categories (by the shape map the manifest names, when it is here with its
  recorded sha256; without it, no category in two tasks), an Object task the images of its
  object, tasks in the rule's order; with a Width benchmark beside them, the Shape and
  Object tasks and their left-out images are rebuilt by the builders' own
  ``shape_benchmark`` / ``object_benchmark`` from those labels and must be the same. Width
  tasks have the binning's sizes and non-overlapping score ranges in ascending order,
  and Width-5 and Width-10 cut one order: each pair of tasks shares as many images as
  their places in it overlap.
- ``source-images``: every benchmark partitions the source's images: its tasks and its
  left-out images (each once, counted by ``counts.excluded``) are ``images_in_source``
  images, the release manifest's ``source.images``, the same images in every benchmark,
  and the images left out for the source's reasons are the same in every benchmark.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

from graspdata.checks.report import CheckReport
from graspdata.cornell.benchmarks import (
    MANIFEST,
    OBJECT_TASKS,
    OWN_EXCLUSIONS,
    SHAPES,
    TASK_TABLE,
    WIDTH_TASKS,
    Benchmark,
    BenchmarkError,
    ImageRecord,
    equal_group_sizes,
    object_benchmark,
    recorded_shape_map,
    shape_benchmark,
)
from graspdata.cornell.reader import ObjectLabel
from graspdata.cornell.release import CornellManifest, benchmark_path

# name -> (the benchmark's manifest.json, its task table's rows)
Tables = Mapping[str, tuple[dict[str, Any], list[dict[str, Any]]]]
_SHOWN = 5  # image ids named per message


def _ids(ids: Sequence[int] | set[int]) -> str:
    shown = sorted(ids)
    return f"{shown[:_SHOWN]}{'…' if len(shown) > _SHOWN else ''}"


def _task_ids(rows: list[dict[str, Any]]) -> dict[int, set[int]]:
    tasks: dict[int, set[int]] = defaultdict(set)
    for row in rows:
        tasks[row["task_index"]].add(row["image_id"])
    return tasks


def _label(row: Mapping[str, Any]) -> tuple[int, str] | None:
    if row["object_id"] is None or row["category"] is None:
        return None
    return row["object_id"], row["category"]


# --- task-membership ------------------------------------------------------------------


def _check_labels(tables: Tables, report: CheckReport) -> bool:
    """One z.txt behind every benchmark: an image's label is the same in every table.
    Whether they agree."""
    agree = True
    seen: dict[int, tuple[str, tuple[int, str] | None]] = {}
    for name, (_, rows) in tables.items():
        for row in rows:
            first = seen.setdefault(row["image_id"], (name, _label(row)))
            if first[1] != _label(row):
                message = (
                    f"image {row['image_id']}: label {_label(row)} (object, category), "
                    f"benchmark {first[0]} has {first[1]}"
                )
                report.add("task-membership", f"{benchmark_path(name)}/{TASK_TABLE}", message)
                agree = False
    return agree


def _usable_images(tables: Tables) -> list[ImageRecord] | None:
    """Every image a benchmark may use, with its label: a Width benchmark's tasks."""
    width = next((name for name in WIDTH_TASKS if name in tables), None)
    if width is None:
        return None
    records = []
    for row in sorted(tables[width][1], key=lambda row: row["image_id"]):
        label = _label(row)  # the builders read only the labels, not the widths
        records.append(ImageRecord(row["image_id"], (), label and ObjectLabel(*label)))
    return records


def _compare_rebuilt(
    name: str,
    info: dict[str, Any],
    rows: list[dict[str, Any]],
    rebuilt: Benchmark,
    report: CheckReport,
) -> None:
    """The tasks and own left-out images of a benchmark against the builder's from the
    release's labels."""
    table, where = f"{benchmark_path(name)}/{TASK_TABLE}", f"{benchmark_path(name)}/{MANIFEST}"
    held = _task_ids(rows)
    names = [task["name"] for task in info["tasks"]]
    if names != [task.name for task in rebuilt.tasks]:
        message = f"tasks {names}, the rule gives {[task.name for task in rebuilt.tasks]}"
        report.add("task-membership", where, message)
        return
    for task in rebuilt.tasks:
        ids = held.get(task.index, set())
        difference = _difference(ids, set(task.image_ids))
        if difference:
            report.add("task-membership", table, f"task {task.name}: {difference}")
    for reason in OWN_EXCLUSIONS[name]:
        listed = set(info["excluded_image_ids"].get(reason, []))
        difference = _difference(listed, set(rebuilt.excluded.get(reason, ())))
        if difference:
            report.add("task-membership", where, f"excluded_image_ids[{reason!r}]: {difference}")


def _difference(held: set[int], expected: set[int]) -> str:
    """What a set of images has that the rule's lacks, and the other way round ('' if none)."""
    parts = []
    if held - expected:
        parts.append(f"images {_ids(held - expected)} the rule does not give it")
    if expected - held:
        parts.append(f"lacks images {_ids(expected - held)} the rule gives it")
    return "; ".join(parts)


def _check_shape(
    info: dict[str, Any],
    rows: list[dict[str, Any]],
    usable: list[ImageRecord] | None,
    report: CheckReport,
) -> None:
    table, where = (
        f"{benchmark_path('shape')}/{TASK_TABLE}",
        f"{benchmark_path('shape')}/{MANIFEST}",
    )
    names = [task["name"] for task in info["tasks"]]
    if names != list(SHAPES) or any(t.get("shape") != t["name"] for t in info["tasks"]):
        report.add("task-membership", where, f"tasks {names}, the rule gives {list(SHAPES)}")
        return
    try:
        shape_map = recorded_shape_map(info["notes"].get("shape_map") or [])
    except (BenchmarkError, OSError):
        shape_map = None
    tasks_of: dict[str, set[str]] = defaultdict(set)
    for row in rows:
        if _label(row) is None:
            report.add("task-membership", table, f"image {row['image_id']}: no z.txt label")
            continue
        tasks_of[row["category"]].add(row["task"])
        if shape_map is not None and shape_map.shape_of(row["category"]) != row["task"]:
            shape = shape_map.shape_of(row["category"])
            message = (
                f"image {row['image_id']}: category {row['category']!r} is in task "
                f"{row['task']}, the shape map gives "
                f"{'no shape' if shape is None else shape}"
            )
            report.add("task-membership", table, message)
    for category, tasks in sorted(tasks_of.items()):
        if len(tasks) > 1:
            message = f"category {category!r} is in tasks {sorted(tasks)} (one shape each)"
            report.add("task-membership", table, message)
    if shape_map is not None and usable is not None:
        _compare_rebuilt("shape", info, rows, shape_benchmark(usable, shape_map), report)


def _check_object(
    info: dict[str, Any],
    rows: list[dict[str, Any]],
    usable: list[ImageRecord] | None,
    report: CheckReport,
) -> None:
    table = f"{benchmark_path('object')}/{TASK_TABLE}"
    where = f"{benchmark_path('object')}/{MANIFEST}"
    tasks = info["tasks"]
    held = _task_ids(rows)
    categories: dict[int, set[str]] = defaultdict(set)
    for row in rows:
        task = next((t for t in tasks if t["index"] == row["task_index"]), None)
        if _label(row) is None or task is None or row["object_id"] != task.get("object_id"):
            message = (
                f"image {row['image_id']}: object {row['object_id']} is in task {row['task']} "
                f"of object {None if task is None else task.get('object_id')}"
            )
            report.add("task-membership", table, message)
            continue
        categories[task["index"]].add(row["category"])
    objects = Counter(task.get("object_id") for task in tasks)
    for object_id, number in sorted(objects.items(), key=str):
        if number > 1:
            report.add("task-membership", where, f"object {object_id} has {number} tasks")
    for task in tasks:
        if task["name"] != f"object-{task.get('object_id')}":
            message = f"task {task['name']} is the task of object {task.get('object_id')}"
            report.add("task-membership", where, message)
        if sorted(categories[task["index"]]) != (task.get("categories") or []):
            message = (
                f"task {task['name']}: categories {task.get('categories')}, its images' are "
                f"{sorted(categories[task['index']])}"
            )
            report.add("task-membership", where, message)
    ranked = sorted(tasks, key=lambda t: (-len(held.get(t["index"], ())), t.get("object_id")))
    if [t["index"] for t in ranked] != [t["index"] for t in tasks]:
        message = "tasks not in descending image count (ties by the smaller object id): "
        report.add("task-membership", where, message + str([t["name"] for t in ranked]))
    available = info["notes"].get("objects_available")
    if isinstance(available, int) and len(tasks) != min(OBJECT_TASKS, available):
        message = (
            f"{len(tasks)} tasks of {available} objects available, the rule takes "
            f"{min(OBJECT_TASKS, available)}"
        )
        report.add("task-membership", where, message)
    if usable is not None:
        rebuilt = object_benchmark(usable, OBJECT_TASKS, "object")
        _compare_rebuilt("object", info, rows, rebuilt, report)
        if available != rebuilt.notes["objects_available"]:
            message = (
                f"notes.objects_available {available}, the images have "
                f"{rebuilt.notes['objects_available']} objects"
            )
            report.add("task-membership", where, message)


def _positions(info: dict[str, Any], rows: list[dict[str, Any]]) -> list[int]:
    """Where each task of a Width benchmark starts in the score order (and the end)."""
    held = _task_ids(rows)
    sizes = [len(held.get(task["index"], ())) for task in info["tasks"]]
    return [sum(sizes[:index]) for index in range(len(sizes) + 1)]


def _check_width(
    name: str, info: dict[str, Any], rows: list[dict[str, Any]], report: CheckReport
) -> None:
    where = f"{benchmark_path(name)}/{MANIFEST}"
    tasks = info["tasks"]
    if len(tasks) != WIDTH_TASKS[name]:
        report.add("task-membership", where, f"{len(tasks)} tasks, {name} has {WIDTH_TASKS[name]}")
        return
    held = _task_ids(rows)
    sizes = [len(held.get(task["index"], ())) for task in tasks]
    if sizes != equal_group_sizes(len(rows), len(tasks)):
        message = (
            f"task sizes {sizes}, the binning's for {len(rows)} images are "
            f"{equal_group_sizes(len(rows), len(tasks))}"
        )
        report.add("task-membership", where, message)
    previous = None
    for task in tasks:
        low, high = task.get("min_mean_width_px"), task.get("max_mean_width_px")
        if low is None or high is None or low > high or (previous is not None and low < previous):
            message = f"task {task['name']}: scores {low}..{high} px are not ascending"
            message += f" (the previous task's reach {previous})" if previous is not None else ""
            report.add("task-membership", where, message)
        previous = high if high is not None else previous


def _check_width_pair(tables: Tables, report: CheckReport) -> None:
    """Width-5 and Width-10 cut the same score order: each pair of tasks shares as many
    images as their places in it overlap."""
    (info5, rows5), (info10, rows10) = tables["width5"], tables["width10"]
    starts5, starts10 = _positions(info5, rows5), _positions(info10, rows10)
    held5, held10 = _task_ids(rows5), _task_ids(rows10)
    for i, task5 in enumerate(info5["tasks"]):
        for j, task10 in enumerate(info10["tasks"]):
            overlap = min(starts5[i + 1], starts10[j + 1]) - max(starts5[i], starts10[j])
            shared = held5.get(task5["index"], set()) & held10.get(task10["index"], set())
            if len(shared) != max(overlap, 0):
                message = (
                    f"task {task10['name']} shares {len(shared)} images with width5's "
                    f"{task5['name']}; cut from one score order they share {max(overlap, 0)}"
                )
                report.add("task-membership", f"{benchmark_path('width10')}/{TASK_TABLE}", message)


def check_membership(tables: Tables, report: CheckReport) -> None:
    """``task-membership`` over the release's readable benchmarks."""
    # labels that disagree name the tables; rebuilding from one of them would blame others
    usable = _usable_images(tables) if _check_labels(tables, report) else None
    for name, (info, rows) in tables.items():
        if name == "shape":
            _check_shape(info, rows, usable, report)
        elif name == "object":
            _check_object(info, rows, usable, report)
        elif name in WIDTH_TASKS:
            _check_width(name, info, rows, report)
    if "width5" in tables and "width10" in tables:
        _check_width_pair(tables, report)


# --- source-images --------------------------------------------------------------------


def _source_exclusions(name: str, info: dict[str, Any]) -> dict[str, list[int]]:
    own = OWN_EXCLUSIONS.get(name, ())
    return {r: sorted(ids) for r, ids in info["excluded_image_ids"].items() if r not in own}


def check_source_images(tables: Tables, manifest: CornellManifest, report: CheckReport) -> None:
    """``source-images``: every benchmark partitions the same source images."""
    first: tuple[str, set[int], dict[str, list[int]]] | None = None
    for name, (info, rows) in tables.items():
        where = f"{benchmark_path(name)}/{MANIFEST}"
        excluded = info["excluded_image_ids"]
        counts = info["counts"]
        for reason in sorted(set(excluded) | set(counts["excluded"])):
            number, ids = counts["excluded"].get(reason), excluded.get(reason, [])
            if number != len(ids):
                message = f"counts.excluded[{reason!r}] = {number}, {len(ids)} images listed"
                report.add("source-images", where, message)
        left_out = Counter(i for ids in excluded.values() for i in ids)
        twice = {i for i, n in left_out.items() if n > 1}
        if twice:
            report.add("source-images", where, f"images {_ids(twice)} left out for two reasons")
        images = {row["image_id"] for row in rows} | set(left_out)
        if len(images) != counts["images_in_source"]:
            message = (
                f"counts.images_in_source = {counts['images_in_source']}, its tasks and "
                f"left-out images are {len(images)}"
            )
            report.add("source-images", where, message)
        if counts["images_in_source"] != manifest.source.images:
            message = (
                f"counts.images_in_source = {counts['images_in_source']}, the release "
                f"manifest's source.images = {manifest.source.images}"
            )
            report.add("source-images", where, message)
        source_reasons = _source_exclusions(name, info)
        if first is None:
            first = (name, images, source_reasons)
            continue
        if images != first[1]:
            parts = [f"images {_ids(images - first[1])} only here"] if images - first[1] else []
            parts += [f"images {_ids(first[1] - images)} only there"] if first[1] - images else []
            message = f"tasks and left-out images differ from benchmark {first[0]}'s: "
            report.add("source-images", where, message + "; ".join(parts))
        if source_reasons != first[2]:
            message = (
                f"images left out for the source's reasons {source_reasons}, benchmark "
                f"{first[0]} leaves out {first[2]}"
            )
            report.add("source-images", where, message)
