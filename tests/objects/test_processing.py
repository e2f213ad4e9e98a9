"""Per-object processing: canonical frame, mass, hulls, clouds, MJCF, cache and atomicity."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
import trimesh

from graspdata.objects import hull_cache, processing
from graspdata.objects.mjcf import drop_scene_spec, load_object_spec
from graspdata.objects.pointcloud import sample_surface_cloud
from graspdata.objects.processing import ObjectJob, process_object
from graspdata.objects.sources import ObjectSource
from tests.conftest import box_mesh, can_mesh, write_mesh


def _job(tmp_path, mesh, processing_config, name="thing", mass_kg=None, suffix=".stl"):
    path = write_mesh(tmp_path / "in" / f"{name}{suffix}", mesh)
    source = ObjectSource(
        object_id=name,
        name=name,
        source="mesh-dir",
        family="test",
        source_path=str(path),
        mass_kg=mass_kg,
    )
    return ObjectJob(source, processing_config, tmp_path / "objects")


def test_object_folder_is_complete_and_centred(tmp_path, fast_processing):
    mesh = box_mesh((0.04, 0.06, 0.08))
    mesh.apply_translation([0.3, -0.2, 0.1])  # off-origin source frame
    outcome = process_object(_job(tmp_path, mesh, fast_processing, mass_kg=0.25))
    record = outcome.record
    assert record["status"] == "ok"
    folder = tmp_path / "objects" / "thing"
    assert sorted(p.name for p in folder.iterdir()) == [
        "cloud.npz",
        "hull_000.stl",
        "mesh.obj",
        "meta.json",
        "object.xml",
    ]
    processed = trimesh.load(folder / "mesh.obj", force="mesh")
    assert np.allclose(processed.center_mass, 0.0, atol=1e-6)
    assert record["mass_kg"] == pytest.approx(0.25)
    assert record["density_kg_m3"] == pytest.approx(0.25 / (0.04 * 0.06 * 0.08), rel=1e-4)
    assert record["n_hulls"] == 1 and record["hull_vertices"] == [8]
    model = load_object_spec(folder).compile()
    body = model.body("object")
    assert model.body_mass[body.id] == pytest.approx(0.25)
    # Box inertia about the COM: m (b^2 + c^2) / 12 on each principal axis.
    expected = sorted(
        0.25 * (a * a + b * b) / 12 for a, b in [(0.06, 0.08), (0.04, 0.08), (0.04, 0.06)]
    )
    assert sorted(model.body_inertia[body.id]) == pytest.approx(expected, rel=1e-3)


def test_density_gives_mass_when_none_is_known(tmp_path, fast_processing):
    record = process_object(_job(tmp_path, box_mesh((0.1, 0.1, 0.1)), fast_processing)).record
    assert record["mass_kg"] == pytest.approx(0.5, rel=1e-4)  # 500 kg/m3 x 1 litre


def test_nonconvex_object_gets_several_capped_hulls(tmp_path, fast_processing):
    torus = trimesh.creation.torus(0.04, 0.012, major_sections=32, minor_sections=16)
    record = process_object(_job(tmp_path, torus, fast_processing, name="ring")).record
    assert record["status"] == "ok"
    assert 2 <= record["n_hulls"] <= fast_processing.coacd.max_convex_hull
    assert max(record["hull_vertices"]) <= fast_processing.coacd.max_ch_vertex
    assert 0.8 < record["hull_volume_ratio"] < 1.2
    # coacd's own hulls fit within ~0.1 mm; reduction adds at most the tolerance
    assert record["hull_gap_m"] <= fast_processing.coacd.hull_tolerance_m + 0.0005


def test_dropped_object_comes_to_rest_on_its_hulls(tmp_path, fast_processing):
    process_object(_job(tmp_path, can_mesh(0.033, 0.1), fast_processing, name="can"))
    model = drop_scene_spec(tmp_path / "objects" / "can", height_m=0.1).compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=1500)
    assert data.ncon >= 3
    height = data.qpos[2]
    # Standing (half height 0.05) or lying (radius 0.033), never sunk or floating.
    assert min(abs(height - 0.05), abs(height - 0.033)) < 0.004
    assert np.linalg.norm(data.qvel) < 1e-2


def test_point_cloud_lies_on_the_surface_with_outward_normals():
    mesh = trimesh.creation.icosphere(3, radius=0.05)
    for method in ("uniform", "farthest"):
        points, normals = sample_surface_cloud(mesh, 300, method, seed=4)
        assert points.shape == (300, 3) and points.dtype == np.float32
        assert np.allclose(np.linalg.norm(points, axis=1), 0.05, atol=5e-4)
        assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
        assert np.all(np.sum(points * normals, axis=1) > 0)  # outward on a sphere
    again, _ = sample_surface_cloud(mesh, 300, "farthest", seed=4)
    assert np.array_equal(points, again)


def test_farthest_point_sampling_spreads_points_better_than_uniform():
    mesh = box_mesh((0.2, 0.02, 0.02))

    def min_spacing(points):
        distances = np.linalg.norm(points[:, None] - points[None], axis=-1)
        np.fill_diagonal(distances, np.inf)
        return distances.min()

    uniform, _ = sample_surface_cloud(mesh, 200, "uniform", seed=1)
    farthest, _ = sample_surface_cloud(mesh, 200, "farthest", seed=1)
    assert min_spacing(farthest) > 3 * min_spacing(uniform)


def test_second_run_is_a_cache_hit_and_does_no_decomposition(
    tmp_path, fast_processing, monkeypatch
):
    job = _job(tmp_path, can_mesh(), fast_processing)
    first = process_object(job)
    assert not first.cache_hit
    meta_before = (tmp_path / "objects" / "thing" / "meta.json").read_bytes()

    def no_coacd(*args, **kwargs):
        raise AssertionError("coacd ran on a cache hit")

    monkeypatch.setattr(hull_cache, "decompose", no_coacd)
    second = process_object(job)
    assert second.cache_hit
    assert second.record == first.record
    assert (tmp_path / "objects" / "thing" / "meta.json").read_bytes() == meta_before


def test_changed_settings_or_source_miss_the_cache(tmp_path, fast_processing):
    job = _job(tmp_path, can_mesh(), fast_processing)
    key = process_object(job).record["cache_key"]
    denser = fast_processing.model_copy(update={"density_kg_m3": 900.0})
    assert process_object(ObjectJob(job.source, denser, job.objects_dir)).record["cache_key"] != key
    write_mesh(tmp_path / "in" / "thing.stl", can_mesh(0.04))
    changed = process_object(job)
    assert not changed.cache_hit and changed.record["cache_key"] != key


def test_a_cached_folder_whose_files_changed_is_built_again(tmp_path, fast_processing):
    job = _job(tmp_path, can_mesh(), fast_processing)
    first = process_object(job)
    folder = tmp_path / "objects" / "thing"
    hull = sorted(folder.glob("hull_*.stl"))[0]
    good = hull.read_bytes()
    hull.write_bytes(good[:100])  # a damaged disk, a stray edit: the key still matches
    again = process_object(job)
    assert not again.cache_hit and again.record == first.record
    assert hull.read_bytes() == good
    assert process_object(job).cache_hit


def test_failed_write_leaves_no_half_written_folder(tmp_path, fast_processing, monkeypatch):
    job = _job(tmp_path, box_mesh(), fast_processing)

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(processing.np, "savez", disk_full)
    with pytest.raises(OSError):
        process_object(job)
    assert not (tmp_path / "objects" / "thing").exists()
    assert not any(p.name.startswith(".thing") for p in (tmp_path / "objects").iterdir())


def test_rejection_is_recorded_and_cached(tmp_path, fast_processing):
    path = tmp_path / "in" / "broken.obj"
    path.parent.mkdir(parents=True)
    path.write_bytes(b"")
    source = ObjectSource("broken", "broken", "mesh-dir", "test", str(path))
    job = ObjectJob(source, fast_processing, tmp_path / "objects")
    outcome = process_object(job)
    assert outcome.record["status"] == "rejected"
    assert outcome.record["error"] == "empty file"
    meta = json.loads((tmp_path / "objects" / "broken" / "meta.json").read_text())
    assert meta["record"]["status"] == "rejected"
    assert process_object(job).cache_hit
