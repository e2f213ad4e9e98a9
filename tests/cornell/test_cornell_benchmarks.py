"""Benchmarks on the hand-made tree: known task membership, splits, manifest, Parquet."""

from __future__ import annotations

import json

import jsonschema
import pyarrow.parquet as pq
import pytest

from graspdata.cornell.benchmarks import (
    SHAPES,
    TASK_TABLE_SCHEMA,
    BenchmarkError,
    build_benchmark,
    equal_group_sizes,
    load_shape_map,
    mean_of_largest,
    read_shape_map_file,
    split_ids,
    split_seed,
    validation_size,
    write_benchmark,
)
from graspdata.cornell.reader import MissingLabelsError, open_cornell
from graspdata.schemas import load_schema
from tests.cornell.tree import OBJECT_TASKS, SHAPE_TASKS, WIDTH5_TASKS, WIDTH10_TASKS


@pytest.fixture
def source(cornell_root):
    return open_cornell(cornell_root)


def members(result):
    return [task.image_ids for task in result.benchmark.tasks]


def test_mean_of_largest_and_group_sizes():
    assert mean_of_largest([1, 9, 8, 7, 6, 5, 2]) == pytest.approx(7.0)
    assert mean_of_largest([4, 2]) == pytest.approx(3.0)
    assert mean_of_largest([]) is None
    assert equal_group_sizes(13, 5) == [3, 3, 3, 2, 2]
    assert equal_group_sizes(885, 10) == [89] * 5 + [88] * 5


def test_width5_membership_is_known(source):
    result = build_benchmark("width5", source, seed=1)
    assert members(result) == list(WIDTH5_TASKS)
    assert [t.name for t in result.benchmark.tasks] == [f"width-{i:02d}" for i in range(5)]
    assert result.benchmark.excluded == {"no positive rectangle": (201,)}
    widths = [t.details["max_mean_width_px"] for t in result.benchmark.tasks]
    assert widths == sorted(widths)  # narrow -> wide


def test_width10_sizes_differ_by_at_most_one(source):
    result = build_benchmark("width10", source, seed=1)
    assert members(result) == list(WIDTH10_TASKS)
    sizes = [len(ids) for ids in members(result)]
    assert max(sizes) - min(sizes) <= 1


def test_object_tasks_follow_count_then_smaller_id(source):
    result = build_benchmark("object", source, seed=1)
    tasks = result.benchmark.tasks
    assert [(t.details["object_id"], t.image_ids) for t in tasks] == list(OBJECT_TASKS)
    assert result.benchmark.excluded == {"no positive rectangle": (201,), "no z.txt entry": (208,)}
    assert tasks[0].details["categories"] == ["mug"]


def test_shape_tasks_and_unmapped_categories_are_reported(source):
    result = build_benchmark("shape", source, seed=1)
    assert [t.name for t in result.benchmark.tasks] == list(SHAPES)
    assert dict(zip(SHAPES, members(result), strict=True)) == SHAPE_TASKS
    assert result.benchmark.notes["unmapped_categories"] == {"gizmo": 1}
    assert result.benchmark.excluded["category not in shape map"] == (202,)


def test_user_shape_map_overrides_or_replaces(source, tmp_path):
    extra = tmp_path / "extra.toml"
    extra.write_text('[categories]\nGizmo = "long"\nbowl = "round"\n')
    result = build_benchmark("shape", source, seed=1, shape_map=load_shape_map(extra))
    tasks = dict(zip(SHAPES, members(result), strict=True))
    assert tasks["long"] == (202, 204)  # 201 has no positive rectangle
    assert tasks["round"] == (195, 197, 199, 205)
    assert result.benchmark.notes["unmapped_categories"] == {}
    only = tmp_path / "only.toml"
    only.write_text('replace = true\n[categories]\nbowl = "rim"\n')
    replaced = build_benchmark("shape", source, seed=1, shape_map=load_shape_map(only))
    assert replaced.benchmark.tasks[1].image_ids == (195, 197)
    assert "mug" in replaced.benchmark.notes["unmapped_categories"]


def test_bad_shape_maps_are_errors(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[categories]\nbowl = "cylinder"\n')
    with pytest.raises(BenchmarkError, match="bad.toml: categories.bowl"):
        read_shape_map_file(path)
    path.write_text('[categories]\nbowl = "rim"\nBowl = "round"\n')
    with pytest.raises(BenchmarkError, match="conflicts"):
        read_shape_map_file(path)
    path.write_text('[category]\nbowl = "rim"\n')
    with pytest.raises(BenchmarkError, match="unknown keys"):
        read_shape_map_file(path)


def test_shipped_shape_map_covers_the_papers_examples():
    shape_map = load_shape_map()
    assert set(shape_map.categories.values()) == set(SHAPES)
    examples = {
        "box": "rectangular",
        "remote": "rectangular",
        "bowl": "rim",
        "frisbee": "rim",
        "stick": "long",
        "apple": "round",
        "potato": "round",
        "spatula": "handle",
        "toothbrush": "handle",
    }
    assert {name: shape_map.shape_of(name) for name in examples} == examples
    assert shape_map.shape_of("Remote-Control") == "rectangular"
    assert shape_map.shape_of("no such thing") is None


def test_shape_and_object_need_z_file(unlabelled_root):
    source = open_cornell(unlabelled_root)
    for name in ("shape", "object"):
        with pytest.raises(MissingLabelsError, match=f"the {name} benchmark needs z.txt"):
            build_benchmark(name, source, seed=0)
    assert members(build_benchmark("width5", source, seed=0)) == list(WIDTH5_TASKS)


@pytest.mark.parametrize(
    ("n", "fraction", "n_val"),
    [
        (0, 0.75, 0),
        (1, 0.75, 0),
        (2, 0.75, 1),  # 0.5 rounds up
        (3, 0.75, 1),
        (5, 0.75, 1),  # 1.25
        (6, 0.75, 2),  # 1.5 rounds up
        (10, 0.75, 3),  # 2.5 rounds up
        (89, 0.75, 22),  # 22.25
        (10, 0.8, 2),
        (885, 0.8, 177),
    ],
)
def test_validation_size_rule(n, fraction, n_val):
    assert validation_size(n, fraction) == n_val


def test_split_is_exact_within_rounding_for_every_size():
    for n in range(0, 300):
        assert abs(validation_size(n, 0.75) - n / 4) <= 0.5


def test_split_is_seeded_and_partitions_the_task():
    ids = list(range(1000, 1100))
    first = split_ids(ids, 0.75, split_seed(3, "width5", 2))
    again = split_ids(reversed(ids), 0.75, split_seed(3, "width5", 2))
    other_seed = split_ids(ids, 0.75, split_seed(4, "width5", 2))
    other_task = split_ids(ids, 0.75, split_seed(3, "width5", 3))
    assert first == again
    assert first.val != other_seed.val and first.val != other_task.val
    assert len(first.val) == 25 and len(first.train) == 75
    assert sorted(first.train + first.val) == ids


def test_every_task_is_split_75_25(source):
    result = build_benchmark("width5", source, seed=7)
    for task, split in zip(result.benchmark.tasks, result.splits, strict=True):
        assert sorted(split.train + split.val) == sorted(task.image_ids)
        assert len(split.val) == validation_size(len(task.image_ids), 0.75)


def test_written_benchmark_table_and_manifest(source, tmp_path):
    result = build_benchmark("object", source, seed=5)
    target = write_benchmark(result, source, tmp_path / "out")
    assert target == tmp_path / "out" / "object"
    table = pq.read_table(target / "tasks.parquet")
    assert table.schema.equals(TASK_TABLE_SCHEMA, check_metadata=False)
    rows = table.to_pylist()
    assert len(rows) == 12  # 2 + 2 + 8 single-image objects
    assert rows[0] == {
        "image_id": rows[0]["image_id"],
        "object_id": 3,
        "category": "mug",
        "task": "object-3",
        "task_index": 0,
        "split": rows[0]["split"],
    }
    assert {r["image_id"] for r in rows if r["task_index"] == 0} == {196, 198}
    for row in rows:  # the published row contract, not only the Arrow types
        jsonschema.validate(row, load_schema("cornell-tasks"))
    manifest = json.loads((target / "manifest.json").read_text())
    jsonschema.validate(manifest, load_schema("cornell-benchmark"))
    assert manifest["task_order"] == [f"object-{o}" for o, _ in OBJECT_TASKS]
    assert manifest["seed"] == 5 and manifest["train_fraction"] == 0.75
    assert manifest["counts"]["images_in_tasks"] == 12
    assert manifest["counts"]["train"] + manifest["counts"]["val"] == 12
    assert manifest["source"]["nan_rectangles_skipped"] == 1
    assert manifest["source"]["images_with_nan_rectangles"] == [201]
    assert set(manifest["reconstructions"]) == {
        "object_identity",
        "selection",
        "order",
        "split",
    }
    assert all({"name", "text", "reconstruction"} <= set(rule) for rule in manifest["rules"])


def test_rebuilding_with_the_same_seed_is_byte_identical(source, tmp_path):
    first = write_benchmark(build_benchmark("width10", source, seed=9), source, tmp_path / "a")
    second = write_benchmark(build_benchmark("width10", source, seed=9), source, tmp_path / "b")
    assert (first / "manifest.json").read_bytes() == (second / "manifest.json").read_bytes()
    assert pq.read_table(first / "tasks.parquet").equals(pq.read_table(second / "tasks.parquet"))


def _image_file(root, image_id, suffix):
    return next(root.rglob(f"pcd{image_id:04d}{suffix}"))


def test_images_with_unreadable_files_are_left_out_when_built(cornell_root):
    """A missing or truncated point cloud, a truncated PNG: named at build, not mid-training."""
    _image_file(cornell_root, 197, ".txt").unlink()
    png = _image_file(cornell_root, 199, "r.png")
    png.write_bytes(png.read_bytes()[:60])
    cloud = _image_file(cornell_root, 205, ".txt")
    text = cloud.read_text()
    cloud.write_text(text[: len(text) // 2])
    result = build_benchmark("width5", open_cornell(cornell_root), seed=1)
    excluded = result.benchmark.excluded
    assert excluded["no point cloud"] == (197,)
    assert excluded["unreadable RGB image"] == (199,)
    assert excluded["truncated point cloud"] == (205,)
    assert excluded["no positive rectangle"] == (201,)
    used = {i for task in result.benchmark.tasks for i in task.image_ids}
    assert not used & {197, 199, 201, 205}
    problems = result.benchmark.notes["unreadable_files"]
    assert problems["0197"] == "pcd0197.txt missing"
    assert problems["0205"].startswith("pcd0205.txt: POINTS ")  # fewer values than points
    assert problems["0199"].startswith("pcd0199r.png: ")


def test_a_point_cloud_header_without_a_count_leaves_its_image_out(cornell_root):
    cloud = _image_file(cornell_root, 195, ".txt")
    text = cloud.read_text()
    lines = [("POINTS" if line.startswith("POINTS") else line) for line in text.splitlines()]
    cloud.write_text("\n".join(lines) + "\n")
    result = build_benchmark("width5", open_cornell(cornell_root), seed=1)
    assert result.benchmark.excluded["unreadable point cloud"] == (195,)


def test_two_points_a_line_are_not_a_truncated_cloud(cornell_root):
    cloud = _image_file(cornell_root, 196, ".txt")
    header, _, data = cloud.read_text().partition("DATA ascii\n")
    rows = data.splitlines()
    paired = [" ".join(rows[i : i + 2]) for i in range(0, len(rows), 2)]
    cloud.write_text(header + "DATA ascii\n" + "\n".join(paired) + "\n")
    assert open_cornell(cornell_root).file_problem(196) is None
