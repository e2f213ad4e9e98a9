"""The sampling stage on real object folders: collision-free pre-grasps, cached reruns."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

from graspdata.config import ObjectSetConfig, ObjectsStageConfig, SampleStageConfig
from graspdata.hands import get_hand
from graspdata.hands.collision import PregraspCollisionChecker
from graspdata.objects.mjcf import load_object_spec
from graspdata.objects.stage import build_objects
from graspdata.sampling import stage as sampling_stage
from graspdata.sampling.stage import build_candidates
from graspdata.schemas import table_problems
from graspdata.workdir import candidates_dir
from tests.conftest import box_mesh, can_mesh, write_mesh

HAND = get_hand("dlr_hit_2")


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    from graspdata.config import ProcessingConfig

    root = tmp_path_factory.mktemp("sampling")
    write_mesh(root / "meshes" / "can.stl", can_mesh(0.033, 0.12))
    write_mesh(root / "meshes" / "box.stl", box_mesh((0.05, 0.06, 0.15)))
    (root / "meshes" / "broken.stl").write_bytes(b"")
    processing = ProcessingConfig.model_validate({"point_count": 256})
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root / "meshes")], processing=processing
    )
    build_objects(root / "work", config)
    return root / "work"


def test_checker_sees_a_hand_inside_the_object_and_not_one_far_away(workdir):
    checker = PregraspCollisionChecker(HAND, load_object_spec(workdir / "objects" / "mesh_can"))
    open_hand = np.zeros(HAND.n_joints)
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    assert checker.penetration_m(np.zeros(3), identity, open_hand) > 0.01  # palm in the can
    assert not checker.collides(np.array([0.5, 0.0, 0.0]), identity, open_hand)


def test_stage_writes_schema_valid_collision_free_candidates(workdir):
    config = SampleStageConfig(candidates_per_object=40)
    summary = build_candidates(workdir, config, seed=0)
    assert [o.object_id for o in summary.outcomes] == ["mesh_box", "mesh_can"]  # broken skipped
    for outcome in summary.outcomes:
        table = pq.read_table(candidates_dir(workdir) / f"{outcome.object_id}.parquet")
        assert table.num_rows == 40 and outcome.n_candidates == 40
        assert table_problems(table.replace_schema_metadata(None), "candidates") == []
        checker = PregraspCollisionChecker(
            HAND, load_object_spec(workdir / "objects" / outcome.object_id)
        )
        rows = table.to_pylist()
        free = [r for r in rows if r["pregrasp_collision_free"]]
        assert len(free) >= 36  # re-drawing finds free pre-grasps almost always
        for row in free:
            assert not checker.collides(
                np.array(row["pregrasp_wrist_translation"]),
                np.array(row["pregrasp_wrist_quaternion_wxyz"]),
                np.array(row["pregrasp_joint_angles"]),
            )


def test_close_pregrasps_are_redrawn_until_free(workdir, tmp_path):
    # Palms pressed onto the surface: first draws collide, re-draws find free poses.
    config = SampleStageConfig(
        candidates_per_object=20, palm_distance_m=(0.001, 0.01), approach_offset_m=0.0
    )
    summary = build_candidates(workdir, config, seed=3)
    table = pq.read_table(candidates_dir(workdir) / "mesh_can.parquet").to_pylist()
    assert sum(r["sample_attempts"] > 1 for r in table) >= 5
    assert summary.outcomes[1].n_collision_free == sum(r["pregrasp_collision_free"] for r in table)


def test_rerun_is_cached_and_identical(workdir, monkeypatch):
    config = SampleStageConfig(candidates_per_object=10)
    build_candidates(workdir, config, seed=1)
    before = (candidates_dir(workdir) / "mesh_can.parquet").read_bytes()

    def no_sampling(*args, **kwargs):
        raise AssertionError("sampled again on a cache hit")

    monkeypatch.setattr(sampling_stage, "sample_candidates", no_sampling)
    again = build_candidates(workdir, config, seed=1)
    assert all(o.cache_hit for o in again.outcomes)
    assert (candidates_dir(workdir) / "mesh_can.parquet").read_bytes() == before
