"""Real-layout sources: a tiny fake YCB tree, an EGAD folder and a mixed mesh folder."""

from __future__ import annotations

from pathlib import Path

import pytest
import trimesh

from graspdata.config import ObjectSetConfig, ObjectsStageConfig
from graspdata.objects.folders import (
    enumerate_egad_dir,
    enumerate_mesh_dir,
    enumerate_ycb_dir,
    ycb_family,
)
from graspdata.objects.stage import build_objects
from tests.conftest import box_mesh, can_mesh, write_mesh


def make_fake_ycb(root: Path) -> Path:
    """google_16k for one object, tsdf fallback for another, one with no mesh at all."""
    can = write_mesh(
        root / "002_master_chef_can" / "google_16k" / "textured.obj", can_mesh(0.05, 0.14)
    )
    text = can.read_text()
    can.write_text("mtllib textured.mtl\nusemtl material_0\n" + text)
    (can.parent / "textured.mtl").write_text("newmtl material_0\nmap_Kd texture_map.png\n")
    write_mesh(root / "011_banana" / "tsdf" / "nontextured.ply", box_mesh((0.03, 0.18, 0.04)))
    (root / "019_pitcher_base" / "poisson").mkdir(parents=True)
    (root / "README.txt").write_text("not an object\n")
    return root


def make_fake_egad(root: Path) -> Path:
    write_mesh(root / "A0.obj", trimesh.creation.icosphere(2, radius=0.05))
    write_mesh(root / "C3.obj", box_mesh((0.1, 0.04, 0.06)))
    return root


def test_ycb_dir_picks_the_best_mesh_of_each_folder(tmp_path):
    sources = enumerate_ycb_dir(make_fake_ycb(tmp_path / "ycb"))
    by_id = {s.object_id: s for s in sources}
    assert sorted(by_id) == ["ycb_002_master_chef_can", "ycb_011_banana", "ycb_019_pitcher_base"]
    assert by_id["ycb_002_master_chef_can"].source_path.endswith("google_16k/textured.obj")
    assert by_id["ycb_011_banana"].source_path.endswith("tsdf/nontextured.ply")
    assert by_id["ycb_011_banana"].family == "banana"
    assert ycb_family("065-a_cups") == "cups"


def test_ycb_dir_builds_and_rejects_the_folder_without_mesh(tmp_path, fast_processing):
    root = make_fake_ycb(tmp_path / "ycb")
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="ycb-dir", path=root)], processing=fast_processing
    )
    summary = build_objects(tmp_path / "work", config)
    status = {r["object_id"]: r for r in summary.records}
    assert status["ycb_002_master_chef_can"]["status"] == "ok"
    assert status["ycb_002_master_chef_can"]["extents_m"][2] == pytest.approx(0.14, rel=1e-4)
    assert status["ycb_011_banana"]["status"] == "ok"
    rejected = status["ycb_019_pitcher_base"]
    assert rejected["status"] == "rejected"
    assert "holds no mesh file" in rejected["error"]


def test_egad_dir_uses_file_names_as_cells(tmp_path, fast_processing):
    root = make_fake_egad(tmp_path / "egad")
    sources = enumerate_egad_dir(root)
    assert [(s.object_id, s.name, s.family) for s in sources] == [
        ("egad_A0", "A0", "A0"),
        ("egad_C3", "C3", "C3"),
    ]
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="egad-dir", path=root)], processing=fast_processing
    )
    summary = build_objects(tmp_path / "work", config)
    assert [r["status"] for r in summary.records] == ["ok", "ok"]


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".glb", ".off"])
def test_mesh_dir_reads_every_supported_format(tmp_path, fast_processing, suffix):
    root = tmp_path / "meshes"
    write_mesh(root / "tools" / f"block{suffix}", box_mesh((0.04, 0.05, 0.06)))
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root)], processing=fast_processing
    )
    (record,) = build_objects(tmp_path / "work", config).records
    assert record["object_id"] == "mesh_tools_block"
    assert record["family"] == "tools"
    assert record["status"] == "ok", record["error"]
    assert sorted(record["extents_m"]) == pytest.approx([0.04, 0.05, 0.06], rel=1e-4)


def test_mesh_dir_keeps_ids_unique_when_stems_collide(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "part.stl", box_mesh())
    write_mesh(root / "part.obj", box_mesh())
    ids = [s.object_id for s in enumerate_mesh_dir(root)]
    assert ids == ["mesh_part", "mesh_part_stl"]  # sorted by path: part.obj, part.stl
    write_mesh(root / "part.ply", box_mesh())  # a third format renames neither
    assert [s.object_id for s in enumerate_mesh_dir(root)] == [
        "mesh_part",
        "mesh_part_ply",
        "mesh_part_stl",
    ]


def test_mesh_dir_family_is_the_top_folder(tmp_path):
    root = tmp_path / "shapenet"
    write_mesh(root / "03797390" / "1a2b" / "models" / "model_normalized.obj", box_mesh())
    write_mesh(root / "loose.stl", box_mesh())
    families = {s.object_id: s.family for s in enumerate_mesh_dir(root)}
    assert families == {
        "mesh_03797390_1a2b_models_model_normalized": "03797390",
        "mesh_loose": "mesh",
    }


def test_mesh_dir_leaves_out_hidden_linked_and_graspdata_outputs(tmp_path, caplog):
    root = tmp_path / "meshes"
    write_mesh(root / "mug.stl", box_mesh())
    write_mesh(root / "cups" / "cup.obj", box_mesh())
    # a workdir and a release built inside the folder (`objects build mesh-dir .`)
    write_mesh(root / "graspdata-work" / "objects" / "mesh_mug" / "mesh.obj", box_mesh())
    (root / "graspdata-work" / "objects" / "objects.parquet").write_bytes(b"PAR1")
    release = root / "releases" / "mine" / "1.0.0"
    write_mesh(release / "meshes" / "mesh_mug" / "mesh.obj", box_mesh())
    (release / "manifest.json").write_text(
        '{"kind": "grasps", "format_version": "3.1.0", "files": {}}'
    )
    write_mesh(root / ".cache" / "old.stl", box_mesh())
    write_mesh(root / "._mug.stl", box_mesh())
    (root / "gone.stl").symlink_to(tmp_path / "missing.stl")
    (root / "loop").symlink_to(root)
    with caplog.at_level("WARNING"):
        ids = [s.object_id for s in enumerate_mesh_dir(root)]
    assert ids == ["mesh_cups_cup", "mesh_mug"]
    assert "left out 6" in caplog.text and "graspdata-work/" in caplog.text
    # a folder that only has a manifest.json of its own is still read
    (root / "cups" / "manifest.json").write_text('{"name": "my cups"}')
    assert [s.object_id for s in enumerate_mesh_dir(root)] == ids


def test_missing_folder_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="is not a folder"):
        enumerate_mesh_dir(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no .obj files"):
        enumerate_egad_dir(tmp_path / "empty")


def test_names_outside_ascii_give_ids_that_stay_apart(tmp_path):
    root = tmp_path / "meshes"
    for name in ("杯.stl", "碗.stl", "äx.stl", "öx.stl", "mug.stl"):
        write_mesh(root / name, box_mesh())
    ids = {s.name: s.object_id for s in enumerate_mesh_dir(root)}
    assert len(set(ids.values())) == 5
    assert ids["mug"] == "mesh_mug"  # ASCII names keep their ids
    assert ids["äx"].startswith("mesh_ax_") and ids["杯"].startswith("mesh_")
    assert ids == {s.name: s.object_id for s in enumerate_mesh_dir(root)}  # stable
