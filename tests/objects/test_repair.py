"""Validation and repair: every kind of bad input gets a status and a one-line reason."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspdata.config import ProcessingConfig
from graspdata.objects.repair import MeshRejected, validate_and_repair
from graspdata.objects.sources import RawMesh, export_ply_bytes
from tests.conftest import box_mesh, can_mesh


def _raw(mesh: trimesh.Trimesh) -> RawMesh:
    return RawMesh(export_ply_bytes(mesh), "ply")


def _stl(mesh: trimesh.Trimesh) -> RawMesh:
    return RawMesh(mesh.export(file_type="stl"), "stl")


CONFIG = ProcessingConfig()


def test_clean_mesh_passes_unchanged():
    result = validate_and_repair(_raw(box_mesh()), CONFIG)
    assert not result.repaired
    assert result.scale == 1.0
    assert result.mesh.is_watertight
    assert result.mesh.volume == pytest.approx(0.05 * 0.07 * 0.09, rel=1e-5)


@pytest.mark.parametrize(
    ("raw", "reason"),
    [
        (RawMesh(b"", "obj"), "empty file"),
        (RawMesh(b"   \n", "stl"), "empty file"),
        (RawMesh(bytes(range(256)) * 8, "ply"), "cannot parse"),
        (RawMesh(b"# only a comment\n", "obj"), "empty mesh"),
    ],
)
def test_unreadable_input_is_rejected(raw, reason):
    with pytest.raises(MeshRejected, match=reason):
        validate_and_repair(raw, CONFIG)


def test_nan_vertices_are_rejected_with_count():
    text = "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
    with pytest.raises(MeshRejected, match=r"1 vertices with non-finite"):
        validate_and_repair(RawMesh(text.encode(), "obj"), CONFIG)


def test_millimetre_mesh_is_rescaled_and_reported():
    mesh = can_mesh()
    mesh.apply_scale(1000.0)
    result = validate_and_repair(_stl(mesh), CONFIG)
    assert result.scale == 0.001
    assert np.max(result.mesh.extents) == pytest.approx(0.1, rel=1e-5)
    assert any("mm -> m" in note for note in result.notes)


@pytest.mark.parametrize("size", [10.0, 25.0, 60.0])
def test_a_size_that_reads_as_millimetres_and_as_centimetres_is_not_guessed(size):
    """25 units is a 2.5 cm object in mm or a 25 cm one in cm: no silent 10x."""
    with pytest.raises(MeshRejected, match="ambiguous units.*set the units"):
        validate_and_repair(_raw(box_mesh((size, size / 2, size / 3))), CONFIG)
    config = ProcessingConfig(units="cm")
    built = validate_and_repair(_raw(box_mesh((size, size / 2, size / 3))), config)
    assert np.max(built.mesh.extents) == pytest.approx(size / 100, rel=1e-5)


@pytest.mark.parametrize(("size", "unit"), [(120.0, "mm"), (8.0, "cm")])
def test_a_size_that_only_one_unit_explains_is_rescaled(size, unit):
    result = validate_and_repair(_raw(box_mesh((size, size / 2, size / 3))), CONFIG)
    assert result.scale == {"mm": 0.001, "cm": 0.01}[unit]
    assert any(f"{unit} -> m" in note for note in result.notes)


def test_face_indices_outside_the_vertices_are_rejected():
    header = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
    header += "property float z\nelement face 4\nproperty list uchar int vertex_indices\n"
    vertices = "0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n"
    for bad in (99, -3):
        faces = f"3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 {bad}\n"
        text = header + "end_header\n" + vertices + faces
        with pytest.raises(MeshRejected, match="face indices outside the 4 vertices"):
            validate_and_repair(RawMesh(text.encode(), "ply"), CONFIG)


def test_a_gltf_with_separate_buffer_files_is_refused_by_name(tmp_path):
    files = box_mesh().export(file_type="gltf")  # {"model.gltf": ..., "gltf_buffer_0.bin": ...}
    (name,) = [n for n in files if n.endswith(".gltf")]
    with pytest.raises(MeshRejected, match=r"buffers are separate files \(gltf_buffer_0.bin, "):
        validate_and_repair(RawMesh(files[name], "gltf"), CONFIG)
    embedded = box_mesh().export(file_type="gltf", embed_buffers=True)
    assert validate_and_repair(RawMesh(embedded["model.gltf"], "gltf"), CONFIG).mesh.is_watertight


def test_a_parser_failure_says_what_the_parser_said():
    with pytest.raises(MeshRejected, match=r"cannot parse as ply: \w+Error: \S"):
        validate_and_repair(RawMesh(b"ply\nformat ascii 1.0\nelement vertex x\n", "ply"), CONFIG)


def test_explicit_units_override_auto():
    config = ProcessingConfig(units="cm")
    mesh = box_mesh((5.0, 7.0, 9.0))
    result = validate_and_repair(_raw(mesh), config)
    assert np.max(result.mesh.extents) == pytest.approx(0.09, rel=1e-5)


@pytest.mark.parametrize("size_m", [1e-4, 50.0e3])
def test_absurd_scale_is_rejected(size_m):
    with pytest.raises(MeshRejected, match="absurd scale"):
        validate_and_repair(_raw(box_mesh((size_m, size_m, size_m))), CONFIG)


def test_small_hole_is_filled():
    mesh = box_mesh()
    mesh.update_faces(np.arange(1, len(mesh.faces)))  # drop one triangle
    result = validate_and_repair(_stl(mesh), CONFIG)
    assert result.mesh.is_watertight
    assert any("filled holes" in note for note in result.notes)
    assert result.mesh.volume == pytest.approx(0.05 * 0.07 * 0.09, rel=1e-3)


def test_large_hole_is_remeshed():
    mesh = can_mesh()
    mesh.update_faces(mesh.face_normals[:, 2] < 0.9)  # remove the whole top cap
    mesh.remove_unreferenced_vertices()
    assert not mesh.is_watertight
    result = validate_and_repair(_stl(mesh), CONFIG)
    assert result.mesh.is_watertight
    assert any("remeshed" in note for note in result.notes)
    assert np.max(result.mesh.extents) == pytest.approx(0.1, rel=0.05)


def test_two_disjoint_bodies_are_rejected():
    first = box_mesh()
    second = box_mesh()
    second.apply_translation([0.2, 0.0, 0.0])
    with pytest.raises(MeshRejected, match=r"2 disjoint bodies"):
        validate_and_repair(_raw(trimesh.util.concatenate([first, second])), CONFIG)


def test_parts_that_overlap_are_named_as_such():
    body = box_mesh()
    handle = box_mesh((0.02, 0.03, 0.05))
    handle.apply_translation([0.03, 0.0, 0.0])  # sticks into the body, as a mug's handle
    with pytest.raises(MeshRejected, match=r"2 separate surfaces that touch or overlap"):
        validate_and_repair(_raw(trimesh.util.concatenate([body, handle])), CONFIG)


def test_tiny_debris_is_dropped():
    body = box_mesh()
    debris = box_mesh((0.003, 0.003, 0.003))
    debris.apply_translation([0.1, 0.0, 0.0])
    result = validate_and_repair(_raw(trimesh.util.concatenate([body, debris])), CONFIG)
    assert len(result.mesh.split(only_watertight=False)) == 1
    assert any("fragment" in note for note in result.notes)


def test_inverted_normals_are_fixed():
    mesh = box_mesh()
    mesh.invert()
    result = validate_and_repair(_raw(mesh), CONFIG)
    assert result.mesh.volume > 0
