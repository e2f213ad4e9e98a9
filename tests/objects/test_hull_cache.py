"""The decomposition cache: hulls reused when only other settings change, byte-identically."""

from __future__ import annotations

import logging

import coacd
import numpy as np
import pytest
import trimesh

from graspdata.atomic import remove_stale_temporaries
from graspdata.config import ObjectSetConfig, ObjectsStageConfig
from graspdata.objects import hull_cache
from graspdata.objects.hull_cache import decomposition_key
from graspdata.objects.processing import ObjectJob, process_object
from graspdata.objects.sources import ObjectSource
from graspdata.objects.stage import STAGE, build_objects
from graspdata.workdir import decompositions_dir, objects_dir, stage_folders
from tests.conftest import can_mesh, write_mesh


def _no_coacd(*args, **kwargs):
    raise AssertionError("coacd ran although its inputs had not changed")


@pytest.fixture
def mesh_folder(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "can.stl", can_mesh())  # nearly convex: a single hull
    write_mesh(root / "ring.obj", trimesh.creation.torus(0.04, 0.012, 32, 16))  # several
    return root


def _build(workdir, root, processing):
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root)], processing=processing
    )
    return build_objects(workdir, config)


def _object_files(workdir):
    """Every file below ``WORKDIR/objects`` (the folders and the table) by relative path."""
    root = objects_dir(workdir)
    return {
        str(path.relative_to(root)): path.read_bytes()
        for path in sorted(root.rglob("*"))
        if path.is_file()
    }


@pytest.mark.parametrize(
    "change",
    [{"point_count": 512}, {"point_sampling": "uniform", "density_kg_m3": 900.0}],
    ids=["point_count", "sampling-and-density"],
)
def test_settings_the_hulls_do_not_depend_on_reuse_them_byte_identically(
    tmp_path, mesh_folder, fast_processing, monkeypatch, change
):
    first = _build(tmp_path / "w1", mesh_folder, fast_processing)
    assert first.hulls_cached == 0
    assert sorted(r["n_hulls"] > 1 for r in first.records) == [False, True]
    assert len(list(decompositions_dir(tmp_path / "w1").glob("*.npz"))) == 2
    changed = fast_processing.model_copy(update=change)

    with monkeypatch.context() as patch:
        patch.setattr(coacd, "run_coacd", _no_coacd)
        warm = _build(tmp_path / "w1", mesh_folder, changed)
    assert warm.cache_hits == 0 and warm.hulls_cached == 2
    line = STAGE.line(warm, 1.0)  # the end-of-run table and the run log say so
    assert line.detail.endswith("; 2 rebuilt on cached hulls") and line.facts["hulls_cached"] == 2
    assert "cached hulls" not in STAGE.line(first, 1.0).detail
    fresh = _build(tmp_path / "w2", mesh_folder, changed)
    assert fresh.hulls_cached == 0

    assert warm.records == fresh.records  # hull_volume_ratio, hull_gap_m, ... exactly
    warm_files, fresh_files = _object_files(tmp_path / "w1"), _object_files(tmp_path / "w2")
    assert sorted(warm_files) == sorted(fresh_files)
    assert {name for name in warm_files if "hull_" in name} >= {
        "mesh_can/hull_000.stl",
        "mesh_ring/hull_001.stl",
    }
    for name in warm_files:
        assert warm_files[name] == fresh_files[name], name
    # and the folder cache still answers a rerun as a whole
    assert _build(tmp_path / "w1", mesh_folder, changed).cache_hits == 2


def test_the_key_is_what_decompose_receives(fast_processing):
    mesh, settings = can_mesh(), fast_processing.coacd
    key = decomposition_key(mesh, settings)
    assert decomposition_key(can_mesh(), settings) == key
    assert decomposition_key(mesh, settings, seed=1) != key
    for change in ({"threshold": 0.05}, {"max_ch_vertex": 32}, {"hull_tolerance_m": 0.001}):
        assert decomposition_key(mesh, settings.model_copy(update=change)) != key
    moved = can_mesh()
    vertices = moved.vertices.copy()
    vertices[0, 0] = np.nextafter(vertices[0, 0], 1.0)  # one vertex, one ulp
    moved.vertices = vertices
    assert decomposition_key(moved, settings) != key
    flipped = can_mesh()
    flipped.faces = np.fliplr(flipped.faces)
    assert decomposition_key(flipped, settings) != key


def _can_job(tmp_path, processing, workdir):
    path = write_mesh(tmp_path / "in" / "can.stl", can_mesh())
    source = ObjectSource("can", "can", "mesh-dir", "test", str(path))
    return ObjectJob(source, processing, objects_dir(workdir), decompositions_dir(workdir))


def _folder(job):
    folder = job.objects_dir / job.source.object_id
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir())}


def _damage(entry, how):
    with np.load(entry, allow_pickle=False) as loaded:
        arrays = {name: loaded[name] for name in loaded.files}
    if how == "truncated":
        entry.write_bytes(entry.read_bytes()[:200])
        return
    if how == "garbage":
        entry.write_bytes(b"not an npz at all")
        return
    if how == "pickled":  # an object array: loading it would unpickle
        arrays["hull_000_vertices"] = np.array([None, "x"], dtype=object)
    elif how == "missing":
        del arrays["hull_000_faces"]
    elif how == "normals":
        arrays["hull_000_face_normals"] = -arrays["hull_000_face_normals"]
    elif how == "faces":
        arrays["hull_000_faces"] = arrays["hull_000_faces"] + 1000
    with open(entry, "wb") as handle:
        np.savez(handle, **arrays)


@pytest.mark.parametrize("how", ["truncated", "garbage", "pickled", "missing", "normals", "faces"])
def test_an_unusable_entry_is_decomposed_again_with_a_warning(
    tmp_path, fast_processing, caplog, how
):
    process_object(_can_job(tmp_path, fast_processing, tmp_path / "w1"))
    (entry,) = decompositions_dir(tmp_path / "w1").glob("*.npz")
    _damage(entry, how)
    changed = fast_processing.model_copy(update={"point_count": 512})
    job = _can_job(tmp_path, changed, tmp_path / "w1")
    with caplog.at_level(logging.WARNING, logger="graspdata.objects.hull_cache"):
        again = process_object(job)
    assert "unusable cached decomposition" in caplog.text and entry.name in caplog.text
    assert not again.cache_hit and not again.hulls_cached
    fresh_job = _can_job(tmp_path, changed, tmp_path / "w2")
    fresh = process_object(fresh_job)
    assert again.record == fresh.record and again.record["status"] == "ok"
    assert _folder(job) == _folder(fresh_job)
    # the entry was written again, whole: the next build takes its hulls from it
    assert (
        entry.read_bytes() == next(decompositions_dir(tmp_path / "w2").glob("*.npz")).read_bytes()
    )
    other = _can_job(
        tmp_path, fast_processing.model_copy(update={"point_count": 64}), tmp_path / "w1"
    )
    assert process_object(other).hulls_cached


def test_a_cache_that_cannot_be_written_is_a_warning(
    tmp_path, fast_processing, monkeypatch, caplog
):
    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(hull_cache, "_write_entry", disk_full)
    with caplog.at_level(logging.WARNING, logger="graspdata.objects.hull_cache"):
        outcome = process_object(_can_job(tmp_path, fast_processing, tmp_path / "w"))
    assert outcome.record["status"] == "ok" and not outcome.hulls_cached
    assert "cannot cache the decomposition" in caplog.text


def test_a_killed_writers_temporary_in_the_cache_is_cleaned_by_the_next_run(tmp_path):
    folder = decompositions_dir(tmp_path)
    folder.mkdir(parents=True)
    leftover = folder / ".abc.npz.k3j9x0_q.tmp"
    leftover.write_bytes(b"half")
    kept = folder / "abc.npz"
    kept.write_bytes(b"whole")
    assert folder.parent in stage_folders(tmp_path)
    assert remove_stale_temporaries(stage_folders(tmp_path), ".graspdata.lock") == [leftover]
    assert kept.exists()
