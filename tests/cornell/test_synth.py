"""Cornell-format synthesis on objects built by the real object stage from trimesh primitives.

The module fixture runs the pipeline (objects stage + Cornell stage) once on a flat box
(0.045 x 0.12 x 0.02 m: the 120 mm side never fits the gripper) and a can; the tests
check the written dataset against independent geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.config import (
    ConfigError,
    parse_config,
)
from graspdata.cornell.benchmarks import BENCHMARK_NAMES, build_benchmark, read_task_table
from graspdata.cornell.reader import open_cornell
from graspdata.cornell.scene import RestingPose, load_visual_mesh
from graspdata.cornell.stage import cornell_benchmarks_dir, cornell_data_dir
from graspdata.cornell.synth import (
    MANIFEST_NAME,
    ObjectSession,
    SynthesisError,
    SynthSettings,
    read_manifest,
    synthesis_objects,
    synthesize,
)
from graspdata.cornell.writer import CornellRecord, CornellWriter
from tests.cornell.pipeline import BOX_EXTENTS_M, IMAGES, SEED, run_cornell_pipeline

SETTINGS = SynthSettings()
CAMERA = SETTINGS.camera


@pytest.fixture(scope="module")
def source(workdir):
    return open_cornell(cornell_data_dir(workdir), round_to_pixels=False)


@pytest.fixture(scope="module")
def manifest(workdir):
    return read_manifest(cornell_data_dir(workdir))


def _images_of(manifest, family):
    return [image for image in manifest["images"] if image["category"] == family]


def _camera_rays(rows, cols):
    directions = np.column_stack(
        [
            (cols - CAMERA.cx) / CAMERA.focal_px,
            -(rows - CAMERA.cy) / CAMERA.focal_px,
            -np.ones(len(rows)),
        ]
    )
    return directions / np.linalg.norm(directions, axis=1, keepdims=True)


def _posed_mesh(workdir, image):
    mesh = load_visual_mesh(workdir / "objects" / image["object_id"])
    pose = RestingPose(
        tuple(image["pose"]["position_m"]), tuple(image["pose"]["quaternion_wxyz"]), 0.0, True
    )
    mesh.apply_transform(pose.transform())
    return mesh


# --- layout and labels ----------------------------------------------------------------


def test_layout_labels_and_object_ids(workdir, source, manifest):
    assert source.image_ids == list(range(100, 100 + IMAGES))
    assert (cornell_data_dir(workdir) / "01" / "pcd0100r.png").is_file()
    objects = {o["object_id"]: o for o in manifest["objects"]}
    assert [o["cornell_object_id"] for o in manifest["objects"]] == [1, 2]
    assert objects["mesh_box_flat"]["image_ids"] == [100, 101, 102, 103, 104]
    assert objects["mesh_can_short"]["image_ids"] == [105, 106, 107, 108, 109]
    assert {i: (label.object_id, label.category) for i, label in source.labels.items()} == {
        **{i: (1, "box") for i in range(100, 105)},
        **{i: (2, "can") for i in range(105, 110)},
    }
    assert source.backgrounds == {
        **{i: "pcdb_0001.png" for i in range(100, 105)},
        **{i: "pcdb_0002.png" for i in range(105, 110)},
    }
    for image_id in source.image_ids:
        assert source.rgb(image_id).shape == (480, 640, 3)
        assert len(source.rectangles(image_id).rectangles) >= 1


def test_poses_are_settled_and_vary(manifest):
    poses = [image["pose"] for image in manifest["images"]]
    assert all(pose["settled"] for pose in poses)
    quaternions = {tuple(np.round(pose["quaternion_wxyz"], 3)) for pose in poses}
    assert len(quaternions) == len(poses)
    for image in _images_of(manifest, "box"):  # a settled box lies on one of its faces
        centre_height_m = image["pose"]["position_m"][2]
        assert min(abs(centre_height_m - e / 2) for e in BOX_EXTENTS_M) < 0.001


# --- the reader round-trips -----------------------------------------------------------


def test_reader_returns_the_rectangles_rgb_and_depth_that_were_rendered(workdir, source, manifest):
    box = synthesis_objects(workdir)[0]
    made = manifest["objects"][0]["image_ids"]
    with ObjectSession(box, SEED, SETTINGS) as session:
        records = [image.record for image in session.images(len(made), made[0])]
    assert [r.image_id for r in records] == made
    for record in records:
        image_id = record.image_id
        assert list(source.rectangles(image_id).rectangles) == list(record.positives)
        negatives = source.rectangles(image_id, negatives=True).rectangles
        assert list(negatives) == list(record.negatives)
        assert np.array_equal(source.rgb(image_id), record.rgb)
        rendered_range_m = np.linalg.norm(record.points_mm, axis=2) / 1000.0
        np.testing.assert_allclose(source.depth(image_id), rendered_range_m, atol=1e-6)


def test_depth_is_the_range_from_the_camera_to_the_posed_mesh_and_table(workdir, source, manifest):
    rng = np.random.default_rng(0)
    for image in manifest["images"][::3]:
        depth = source.depth(image["image_id"])
        mesh = _posed_mesh(workdir, image)
        rows, cols = rng.integers(0, 480, 4000), rng.integers(0, 640, 4000)
        directions = _camera_rays(rows, cols)
        origins = np.tile(CAMERA.position_world, (len(rows), 1))
        hits, ray_index, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=False)
        expected = CAMERA.height_above_table_m / -directions[:, 2]  # the table plane z = 0
        expected[ray_index] = np.linalg.norm(hits - origins[ray_index], axis=1)
        assert ray_index.size > 20  # the object is in view
        np.testing.assert_allclose(depth[rows, cols], expected, atol=1e-4)


# --- where the rectangles are ---------------------------------------------------------


def test_rectangle_centres_show_the_object_not_the_table(source):
    table_z_mm = -1000.0 * CAMERA.height_above_table_m
    for image_id in source.image_ids:
        grid = source.point_cloud(image_id).grid()
        for negatives in (False, True):
            for rectangle in source.rectangles(image_id, negatives).rectangles:
                row, col = rectangle.pixel_center
                assert grid[row, col, 2] > table_z_mm + 3.0, (image_id, rectangle)


def test_opening_width_is_the_box_width_across_the_grasp_axis(workdir, source, manifest):
    clearances_m = 2 * SETTINGS.gripper.jaw_clearance_m
    checked = 0
    for image in _images_of(manifest, "box"):
        # contacts lie between 7 mm and the top; the centre's height is 1 px off at most
        mid_depth_m = CAMERA.height_above_table_m - image["pose"]["position_m"][2]
        box = _posed_mesh(workdir, image).bounding_box_oriented
        axes = box.primitive.transform[:3, :3].T  # rows: the box's edge directions
        extents = box.primitive.extents
        for rectangle in source.rectangles(image["image_id"]).rectangles:
            axis = np.array([math.cos(rectangle.angle), math.sin(rectangle.angle), 0.0])
            across = np.abs(axes @ axis)
            chord_m = np.min(extents[across > 1e-6] / across[across > 1e-6])
            expected_px = (chord_m + clearances_m) * CAMERA.focal_px / mid_depth_m
            assert rectangle.opening_width == pytest.approx(expected_px, abs=2.0)
            assert chord_m < 0.06  # across the 45 or 20 mm side, never the 120 mm one
            checked += 1
    assert checked >= 5


def test_jaw_size_is_the_pad_width_in_pixels(source):
    pad_px = SETTINGS.gripper.jaw_width_m * CAMERA.focal_px / CAMERA.height_above_table_m
    for image_id in source.image_ids:
        for rectangle in source.rectangles(image_id).rectangles:
            assert pad_px <= rectangle.jaw_size <= pad_px * 1.2


def test_positive_contacts_are_antipodal_and_negatives_are_not(manifest):
    cone_deg = math.degrees(math.atan(SETTINGS.gripper.friction_coefficient))
    for image in manifest["images"]:
        for contact in image["positive_contacts"]:
            assert max(contact["cone_angles_deg"]) <= cone_deg
        for contact in image["negative_contacts"]:
            assert max(contact["cone_angles_deg"]) > cone_deg + 10.0
        for contact in image["positive_contacts"] + image["negative_contacts"]:
            first, second = np.array(contact["contacts_m"])
            assert first[2] == pytest.approx(second[2], abs=1e-6)  # horizontal axis
            opening_m = np.linalg.norm(second - first) + sum(contact["clearances_m"])
            assert opening_m <= SETTINGS.gripper.max_opening_m + 1e-6
            assert first[2] - SETTINGS.gripper.fingertip_below_contact_m >= 0.002 - 1e-6


# --- benchmarks and the pipeline stage ------------------------------------------------


def test_all_four_benchmarks_build_with_the_expected_tasks(workdir, source):
    results = {name: build_benchmark(name, source, seed=0) for name in BENCHMARK_NAMES}
    shape = {task.name: task.image_ids for task in results["shape"].benchmark.tasks}
    assert shape["rectangular"] == (100, 101, 102, 103, 104)
    assert shape["round"] == (105, 106, 107, 108, 109)
    assert [len(t.image_ids) for t in results["width10"].benchmark.tasks] == [1] * 10
    assert [t.name for t in results["object"].benchmark.tasks] == ["object-1", "object-2"]
    for name in BENCHMARK_NAMES:
        table = read_task_table(cornell_benchmarks_dir(workdir) / name)
        assert table.num_rows > 0


def test_pipeline_rerun_reuses_the_synthesized_data(workdir, meshes):
    data = cornell_data_dir(workdir)
    before = (data / MANIFEST_NAME).stat().st_mtime_ns
    summary = run_cornell_pipeline(meshes, workdir)
    assert summary.cornell.synthesis.reused
    assert (data / MANIFEST_NAME).stat().st_mtime_ns == before
    assert sorted(summary.cornell.benchmarks) == sorted(BENCHMARK_NAMES)


# --- determinism and the command line -------------------------------------------------


def _files(root):
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_seed_gives_identical_files_and_another_seed_differs(workdir, tmp_path):
    first = synthesize(workdir, tmp_path / "a", images=2, seed=11).out_dir
    again = synthesize(workdir, tmp_path / "b", images=2, seed=11).out_dir
    other = synthesize(workdir, tmp_path / "c", images=2, seed=12).out_dir
    assert _files(first) == _files(again)
    rectangles = "01/pcd0100cpos.txt"
    assert (first / rectangles).read_bytes() != (other / rectangles).read_bytes()


def test_cli_synth_then_show(workdir, tmp_path):
    runner = CliRunner()
    out = tmp_path / "cli"
    args = ["cornell", "synth", "--objects", str(workdir), "--out", str(out), "--images", "2"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "2 images of 2 objects" in " ".join(result.output.split())
    refused = runner.invoke(app, args)
    assert refused.exit_code == 2 and "not empty" in refused.output
    png = tmp_path / "show.png"
    shown = runner.invoke(app, ["cornell", "show", "101", "--source", str(out), "--png", str(png)])
    assert shown.exit_code == 0, shown.output
    assert "object 2 (can)" in " ".join(shown.output.split())
    assert png.stat().st_size > 10_000


def test_streaming_writer_publishes_all_or_nothing(source, tmp_path):
    record = CornellRecord(
        image_id=100,
        rgb=source.rgb(100),
        points_mm=source.point_cloud(100).grid(),
        positives=source.rectangles(100).rectangles,
        object_id=1,
        category="box",
        background_id=1,
    )
    target = tmp_path / "streamed"
    with pytest.raises(RuntimeError, match="interrupted"):
        with CornellWriter(target) as writer:
            writer.add(record)
            raise RuntimeError("interrupted")
    assert not target.exists() and not list(tmp_path.iterdir())
    with pytest.raises(ValueError, match="backgrounds \\[1\\] that were not given"):
        with CornellWriter(target) as writer:
            writer.add(record)
    assert not target.exists()
    with CornellWriter(target) as writer:
        writer.add(record)
        with pytest.raises(ValueError, match="written twice"):
            writer.add(record)
        writer.add_background(1, source.rgb(100))
        writer.add_text("notes.txt", "hello\n")
    assert open_cornell(target).image_ids == [100]
    assert (target / "notes.txt").read_text() == "hello\n"


def test_errors_name_the_problem(tmp_path):
    with pytest.raises(SynthesisError, match="no object table"):
        synthesize(tmp_path / "empty", tmp_path / "out", images=1)
    data = {
        "pipeline": {"name": "c", "stages": ["cornell"]},
        "cornell": {"images": 6, "benchmarks": ["width5", "width10"]},
    }
    with pytest.raises(ConfigError, match="cornell: width10 needs at least 10 images, got 6"):
        parse_config(data, origin="c.toml")


def test_status_is_done_only_when_the_benchmarks_are_published(workdir, tmp_path):
    from graspdata.runs.status import workdir_status

    published = {s.stage: s for s in workdir_status(workdir, workdir / "releases")}
    assert published["cornell"].state == "done", published["cornell"]
    elsewhere = {s.stage: s for s in workdir_status(workdir, tmp_path / "none")}
    assert elsewhere["cornell"].state == "pending"
    assert elsewhere["cornell"].detail.endswith("not published")
