"""The object stage end to end: parallel = inline, reruns are cache hits with identical tables."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import trimesh

from graspdata.config import ObjectSetConfig, ObjectsStageConfig
from graspdata.executors import InlineExecutor, LocalProcessExecutor
from graspdata.objects.stage import ObjectSetError, build_objects, enumerate_sets
from graspdata.objects.table import read_records, table_path
from graspdata.schemas import table_problems
from tests.conftest import box_mesh, can_mesh, write_mesh


@pytest.fixture
def mesh_folder(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "can.stl", can_mesh())
    write_mesh(root / "box.ply", box_mesh())
    write_mesh(root / "ring.obj", trimesh.creation.torus(0.04, 0.012, 32, 16))
    (root / "garbage.stl").write_bytes(b"\x00\x01 not a mesh" * 40)
    return root


def _config(root, processing):
    return ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root)], processing=processing
    )


def test_parallel_and_inline_runs_give_identical_tables(tmp_path, mesh_folder, fast_processing):
    config = _config(mesh_folder, fast_processing)
    with LocalProcessExecutor(2) as executor:
        parallel = build_objects(tmp_path / "a", config, executor=executor)
    inline = build_objects(tmp_path / "b", config, executor=InlineExecutor())
    assert table_path(tmp_path / "a").read_bytes() == table_path(tmp_path / "b").read_bytes()
    assert [r["object_id"] for r in parallel.records] == [
        "mesh_box",
        "mesh_can",
        "mesh_garbage",
        "mesh_ring",
    ]
    assert parallel.status_counts == {"ok": 3, "rejected": 1}
    assert inline.records == parallel.records


def test_rerun_is_all_cache_hits_and_byte_identical(tmp_path, mesh_folder, fast_processing):
    config = _config(mesh_folder, fast_processing)
    build_objects(tmp_path, config)
    first = table_path(tmp_path).read_bytes()
    again = build_objects(tmp_path, config)
    assert again.cache_hits == 4
    assert table_path(tmp_path).read_bytes() == first


def test_table_matches_the_published_schema(tmp_path, mesh_folder, fast_processing):
    build_objects(tmp_path, _config(mesh_folder, fast_processing))
    table = pq.read_table(table_path(tmp_path))
    assert table_problems(table, "objects") == []
    statuses = table.column("status").to_pylist()
    statuses[2] = "maybe"
    broken = table.set_column(table.schema.get_field_index("status"), "status", pa.array(statuses))
    problems = table_problems(broken, "objects")
    assert any("row 2" in p and "maybe" in p for p in problems)


def test_merge_keeps_other_objects(tmp_path, mesh_folder, fast_processing):
    build_objects(tmp_path, _config(mesh_folder, fast_processing))
    other = tmp_path / "other"
    write_mesh(other / "block.stl", box_mesh((0.03, 0.03, 0.05)))
    build_objects(tmp_path, _config(other, fast_processing), merge=True)
    ids = [r["object_id"] for r in read_records(tmp_path)]
    assert ids == ["mesh_box", "mesh_can", "mesh_garbage", "mesh_ring", "mesh_block"]
    build_objects(tmp_path, _config(other, fast_processing), merge=False)
    assert [r["object_id"] for r in read_records(tmp_path)] == ["mesh_block"]


def test_merge_drops_what_left_the_folder_and_keeps_other_folders(
    tmp_path, mesh_folder, fast_processing
):
    other = tmp_path / "other"
    write_mesh(other / "block.stl", box_mesh((0.03, 0.03, 0.05)))
    work = tmp_path / "work"
    build_objects(work, _config(other, fast_processing), merge=True)
    build_objects(work, _config(mesh_folder, fast_processing), merge=True)
    (mesh_folder / "ring.obj").unlink()
    summary = build_objects(work, _config(mesh_folder, fast_processing), merge=True)
    assert summary.cache_hits == 3
    ids = [r["object_id"] for r in read_records(work)]
    assert ids == ["mesh_block", "mesh_box", "mesh_can", "mesh_garbage"]


def test_merge_refuses_an_object_of_another_file_with_the_same_id(tmp_path, fast_processing):
    first, second, work = tmp_path / "mA", tmp_path / "mB", tmp_path / "work"
    write_mesh(first / "box.stl", box_mesh())
    write_mesh(second / "box.stl", can_mesh())
    build_objects(work, _config(first, fast_processing), merge=True)
    before = table_path(work).read_bytes()
    with pytest.raises(ObjectSetError, match=r"'mesh_box' \(.*mA/box.stl in the workdir"):
        build_objects(work, _config(second, fast_processing), merge=True)
    assert table_path(work).read_bytes() == before
    # a second format beside the first in the same folder moves the plain id: no refusal
    write_mesh(first / "box.obj", can_mesh())
    ids = [
        r["object_id"]
        for r in build_objects(work, _config(first, fast_processing), merge=True).records
    ]
    assert ids == ["mesh_box", "mesh_box_stl"]
    (first / "box.obj").unlink()
    build_objects(work, _config(first, fast_processing), merge=True)
    # the same bytes elsewhere, or a folder that moved: the row follows the file
    moved = tmp_path / "moved"
    first.rename(moved)
    summary = build_objects(work, _config(moved, fast_processing), merge=True)
    assert summary.cache_hits == 1
    (row,) = read_records(work)
    assert row["source_path"] == str(moved / "box.stl")


def test_a_rejected_row_keeps_no_figures_of_the_failed_build(tmp_path, fast_processing):
    root = tmp_path / "meshes"
    write_mesh(root / "needle.stl", box_mesh((0.05, 1e-6, 1e-6)))
    (record,) = build_objects(tmp_path / "work", _config(root, fast_processing)).records
    assert record["status"] == "rejected"
    figures = ("scale", "extents_m", "mass_kg", "volume_m3", "n_hulls", "n_points")
    assert {name: record[name] for name in figures} == dict.fromkeys(figures)
    assert record["source_sha256"] and record["cache_key"]


def test_duplicate_object_ids_across_sets_are_an_error(mesh_folder, fast_processing):
    config = ObjectsStageConfig(
        sets=[
            ObjectSetConfig(source="mesh-dir", path=mesh_folder),
            ObjectSetConfig(source="mesh-dir", path=mesh_folder),
        ],
        processing=fast_processing,
    )
    with pytest.raises(ValueError, match="more than once: 'mesh_box' from "):
        enumerate_sets(config, seed=0)


def test_procedural_sets_build_through_the_same_processing(tmp_path, fast_processing):
    config = ObjectsStageConfig(
        sets=[
            ObjectSetConfig(source="ycb-like", count=3),
            ObjectSetConfig(source="egad-like", cells=["A0", "G6"]),
        ],
        processing=fast_processing,
    )
    summary = build_objects(tmp_path, config)
    ids = [r["object_id"] for r in summary.records]
    assert ids == [
        "ycbl_003_cracker_box_00",
        "ycbl_005_tomato_soup_can_00",
        "ycbl_025_mug_00",
        "egadl_A0",
        "egadl_G6",
    ]
    assert all(r["status"] == "ok" for r in summary.records), summary.records
    by_id = {r["object_id"]: r for r in summary.records}
    assert by_id["ycbl_025_mug_00"]["n_hulls"] > 1  # the handle and the hollow need hulls
    assert by_id["ycbl_003_cracker_box_00"]["n_hulls"] == 1
    assert max(by_id["egadl_G6"]["extents_m"]) == pytest.approx(0.1, abs=1e-6)
    assert all(r["source_path"].startswith("procedural:") for r in summary.records)
