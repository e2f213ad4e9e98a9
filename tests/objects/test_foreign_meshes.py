"""Meshes made by other tools are built as the objects they describe, or rejected.

Textured OBJ files (UV and normal seams, several materials), STLs closed by a zero-area
face, millimetre STLs and unit-normalised ShapeNet-like models go through the whole
object stage; every built object is compared with its source.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspdata.config import ObjectSetConfig, ObjectsStageConfig, ProcessingConfig
from graspdata.objects.folders import apply_scales, enumerate_mesh_dir, read_scales
from graspdata.objects.repair import MeshRejected, check_against_source, validate_and_repair
from graspdata.objects.sources import RawMesh
from graspdata.objects.stage import build_objects
from tests.conftest import write_mesh
from tests.objects.foreign_meshes import (
    open_shapenet_like,
    pierced_sphere,
    t_junction_box,
    t_junction_stl,
    textured_obj,
)

CONFIG = ProcessingConfig()
SHAPES = {
    "cereal": trimesh.creation.box((0.03, 0.1, 0.15)),
    "can": trimesh.creation.cylinder(0.033, 0.12, sections=24),
    "lemon": trimesh.creation.icosphere(3, 0.03),
}


def _repair(path, scale=None):
    return validate_and_repair(RawMesh(path.read_bytes(), path.suffix[1:]), CONFIG, scale)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_a_textured_obj_is_one_body_equal_to_its_stl(tmp_path, name):
    shape = SHAPES[name]
    from_obj = _repair(textured_obj(tmp_path / f"{name}.obj", shape))
    from_stl = _repair(write_mesh(tmp_path / f"{name}.stl", shape))
    assert from_obj.notes == [] and from_stl.notes == []
    np.testing.assert_allclose(from_obj.mesh.extents, shape.extents, atol=1e-6)
    assert from_obj.mesh.volume == pytest.approx(shape.volume, rel=1e-4)  # 6 digits
    assert from_obj.mesh.volume == pytest.approx(from_stl.mesh.volume, rel=1e-4)
    assert len(from_obj.mesh.vertices) == len(from_stl.mesh.vertices)


def test_a_zero_area_face_that_closes_an_stl_is_kept(tmp_path):
    mesh = t_junction_box()
    assert mesh.is_watertight and (mesh.area_faces < 1e-12).sum() == 1
    result = _repair(t_junction_stl(tmp_path / "cereal.stl", mesh))
    assert not any("remesh" in note for note in result.notes)
    np.testing.assert_allclose(result.mesh.extents, [0.03, 0.1, 0.15], atol=1e-7)
    assert result.mesh.volume == pytest.approx(0.03 * 0.1 * 0.15, rel=1e-6)


def test_a_nearly_closed_mesh_with_a_hole_is_remeshed_solid_not_hollow(tmp_path):
    """The plain voxel fill leaks through the hole; ray parity keeps the interior."""
    mesh = pierced_sphere()
    result = _repair(write_mesh(tmp_path / "bottle.stl", mesh))
    assert any("filled by ray parity" in note for note in result.notes), result.notes
    solid = trimesh.creation.icosphere(3, 0.04)
    assert result.mesh.volume == pytest.approx(solid.volume, rel=0.08)
    assert result.mesh.contains([[0.0, 0.0, 0.0]])[0]


def test_faces_split_apart_are_several_bodies_not_debris():
    """Six separate open faces of a box: flat pieces count by area, not hull volume."""
    box = trimesh.creation.box((0.03, 0.1, 0.15))
    pieces = []
    for normal in np.vstack([np.eye(3), -np.eye(3)]):
        faces = np.flatnonzero(np.abs(box.face_normals @ normal - 1.0) < 1e-6)
        piece = box.submesh([faces], append=True)
        piece.apply_translation(0.001 * normal)  # the pieces no longer share positions
        pieces.append(piece)
    raw = RawMesh(trimesh.util.concatenate(pieces).export(file_type="stl"), "stl")
    with pytest.raises(MeshRejected, match="6 disjoint bodies"):
        validate_and_repair(raw, CONFIG)


def test_an_open_shapenet_like_model_is_built_at_its_given_scale(tmp_path):
    model = open_shapenet_like()
    assert not model.is_watertight
    path = tmp_path / "table.obj"
    path.write_text(trimesh.exchange.obj.export_obj(model))
    result = _repair(path, scale=0.4)
    assert result.scale == 0.4 and "scale: x0.4 (given)" in result.notes
    assert result.mesh.is_watertight
    np.testing.assert_allclose(result.mesh.extents, 0.4 * model.extents, rtol=0.03)


def test_a_sliver_or_a_shell_is_rejected_against_its_source():
    source = trimesh.creation.box((0.03, 0.1, 0.15))
    sliver = trimesh.creation.box((0.001, 0.002, 0.15))
    with pytest.raises(MeshRejected, match="built extents 0.1 x 0.2 x 15 cm differ"):
        check_against_source(sliver, source, None, CONFIG)
    outer = trimesh.creation.box((0.1, 0.1, 0.1))
    inner = trimesh.creation.box((0.0996, 0.0996, 0.0996))
    inner.invert()
    shell = trimesh.util.concatenate([outer, inner])
    with pytest.raises(MeshRejected, match="2 bodies left after repair"):
        check_against_source(shell, outer, None, CONFIG)
    thin = trimesh.creation.box((0.1, 0.1, 0.001))
    flat_source = trimesh.creation.box((0.1, 0.1, 0.1))
    with pytest.raises(MeshRejected, match="differ"):
        check_against_source(thin, flat_source, 0.002, CONFIG)


def test_a_built_object_must_fill_its_source_hull():
    cylinder = trimesh.creation.cylinder(0.05, 0.1, sections=32)
    check_against_source(cylinder, cylinder, None, CONFIG)  # the source itself passes
    cone = trimesh.creation.cone(0.05, 0.1, sections=32)
    cone.apply_translation(-cone.bounds.mean(axis=0))  # same extents, a third of the volume
    config = ProcessingConfig(min_hull_volume_fraction=0.5)
    with pytest.raises(MeshRejected, match=r"33 % of the source's convex hull"):
        check_against_source(cone, cylinder, None, config)


def test_a_folder_of_foreign_meshes_builds_end_to_end(tmp_path, fast_processing):
    root = tmp_path / "meshes"
    for name, shape in SHAPES.items():
        textured_obj(root / f"{name}.obj", shape)
    t_junction_stl(root / "milk.stl")
    millimetres = trimesh.creation.cylinder(33.0, 120.0, sections=24)
    write_mesh(root / "mm_can.stl", millimetres)
    table = root / "shapenet" / "table" / "model.obj"
    table.parent.mkdir(parents=True)
    table.write_text(trimesh.exchange.obj.export_obj(open_shapenet_like()))
    scales = tmp_path / "scales.json"
    scales.write_text('{"shapenet/table/model": 0.4}')
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root, scales=scales)],
        processing=fast_processing,
    )
    summary = build_objects(tmp_path / "work", config)
    records = {r["name"]: r for r in summary.records}
    assert {n: r["status"] for n, r in records.items()} == {
        "can": "ok",
        "cereal": "ok",
        "lemon": "ok",
        "milk": "ok",
        "mm_can": "repaired",
        "shapenet/table/model": "repaired",
    }, {n: r["error"] for n, r in records.items()}
    for name, shape in SHAPES.items():
        np.testing.assert_allclose(records[name]["extents_m"], shape.extents, atol=1e-6)
    np.testing.assert_allclose(records["mm_can"]["extents_m"], [0.066, 0.066, 0.12], atol=1e-6)
    assert records["mm_can"]["scale"] == 0.001
    assert records["shapenet/table/model"]["scale"] == 0.4


def test_scales_files_are_read_and_checked(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "a.stl", trimesh.creation.box((1, 1, 1)))
    write_mesh(root / "sub" / "b.obj", trimesh.creation.box((1, 1, 1)))
    csv = tmp_path / "scales.csv"
    csv.write_text("name,scale\na,0.1\nsub/b.obj,0.2\n")
    sources = apply_scales(enumerate_mesh_dir(root), root, read_scales(csv), str(csv))
    assert {s.name: s.scale for s in sources} == {"a": 0.1, "sub/b": 0.2}
    bad = tmp_path / "bad.csv"
    bad.write_text("name,scale\na,-1\n")
    with pytest.raises(ValueError, match="'a' has no positive scale"):
        read_scales(bad)
    bad.write_text("file,factor\na,1\n")
    with pytest.raises(ValueError, match="needs the columns name,scale"):
        read_scales(bad)


def test_scales_files_as_people_write_them(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "a.stl", trimesh.creation.box((1, 1, 1)))
    write_mesh(root / "b.stl", trimesh.creation.box((1, 1, 1)))
    sheet = tmp_path / "scales.csv"  # a spreadsheet's export: a BOM, spaces after commas
    sheet.write_bytes("name, scale\na, 0.1\nb.stl, 0.2\n".encode("utf-8-sig"))
    table = read_scales(sheet)
    assert table == {"a": 0.1, "b.stl": 0.2}
    same = tmp_path / "same.json"  # two names of one file, one scale: fine
    same.write_text('{"a": 0.1, "a.stl": 0.1}')
    (source, _) = apply_scales(enumerate_mesh_dir(root), root, read_scales(same), str(same))
    assert source.scale == 0.1
    clash = tmp_path / "clash.json"
    clash.write_text('{"a": 0.1, "a.stl": 0.2}')
    with pytest.raises(ValueError, match=r"a.stl is named with different scales"):
        apply_scales(enumerate_mesh_dir(root), root, read_scales(clash), str(clash))
    truth = tmp_path / "true.json"
    truth.write_text('{"a": true}')
    with pytest.raises(ValueError, match="'a' has no positive scale"):
        read_scales(truth)


def test_an_inertia_that_is_not_positive_definite_is_a_reason_not_a_crash():
    """A mesh that is no closed solid (here inside out) must not reach MuJoCo's compiler."""
    from graspdata.objects.processing import _mass_properties
    from graspdata.objects.sources import ObjectSource

    inside_out = trimesh.creation.box((0.03, 0.1, 0.15))
    inside_out.invert()
    source = ObjectSource("o", "o", "mesh-dir", "mesh", "o.stl")
    with pytest.raises(MeshRejected, match="inertia is not positive definite"):
        _mass_properties(inside_out, source, CONFIG)
