"""The release folder: layout, manifest, encodings, readers, determinism, immutability."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow.parquet as pq
import pytest
import zarr

from graspdata.atomic import sha256_bytes
from graspdata.config import SplitRatios
from graspdata.release.manifest import list_files, manifest_schema_problems
from graspdata.release.plan import PlanError
from graspdata.release.split import expected_counts, ratio_fractions
from graspdata.release.stage import run_release_stage
from graspdata.release.trials import TrialsError, params_sha256
from graspdata.release.writer import ReleaseError, ReleaseExistsError
from graspdata.trial_params import SimParams
from graspdata.workdir import trial_path
from tests.release.conftest import CANDIDATES, copy_workdir, release_config

KEPT = ["mesh_boxes_flat_box", "mesh_boxes_small_box", "mesh_round_can"]


def _manifest(release: Path) -> dict:
    return json.loads((release / "manifest.json").read_text())


def test_layout_holds_every_part(release):
    assert release.parts[-2:] == ("testset", "1.0.0")
    for relpath in (
        "manifest.json",
        "objects.parquet",
        "grasps/part-00000.parquet",
        "clouds.zarr/zarr.json",
        "hand/dlr_hit_2.xml",
        "hand/hand.json",
        "trial_params.json",
        "data_card.md",
        "plots/success_rate_by_family.png",
    ):
        assert (release / relpath).is_file(), relpath
    for object_id in KEPT:
        names = sorted(p.name for p in (release / "meshes" / object_id).iterdir())
        assert names[0] == "hull_000.stl" and names[-2:] == ["mesh.obj", "object.xml"]
    assert not (release / "meshes" / "mesh_round_ball").exists()


def test_manifest_lists_every_other_file_and_obeys_its_schema(release):
    manifest = _manifest(release)
    assert manifest_schema_problems(manifest) == []
    assert manifest["files"] == list_files(release)
    assert "manifest.json" not in manifest["files"]
    assert manifest["experience_order"] == KEPT
    assert manifest["hand"]["mjcf"] == "hand/dlr_hit_2.xml"
    assert manifest["hand"]["root_body"] == "hand_base"
    assert len(manifest["hand"]["joint_names"]) == 20
    assert manifest["counts"]["objects_total"] == 4 and manifest["counts"]["objects_kept"] == 3
    assert manifest["counts"]["drop_reasons"]["too_few_successes"] == 1
    assert manifest["pipeline_config"]["release"]["version"] == manifest["version"] == "1.0.0"
    assert not any(k in json.dumps(manifest) for k in ("timestamp", "created_at", "date"))


def test_tables_open_with_pyarrow_pandas_polars_and_duckdb(release):
    grasps = pq.read_table(release / "grasps")
    frame = pd.read_parquet(release / "grasps")
    polar = pl.read_parquet(release / "grasps" / "*.parquet")
    objects = pd.read_parquet(release / "objects.parquet")
    split_counts = duckdb.sql(
        f"SELECT split, count(*) FROM '{release}/grasps/*.parquet' GROUP BY split ORDER BY split"
    ).fetchall()
    manifest = _manifest(release)
    assert grasps.num_rows == len(frame) == polar.height == manifest["counts"]["grasps_total"]
    assert dict(split_counts) == manifest["counts"]["grasps"]
    assert len(frame["joint_angles"].iloc[0]) == 20
    assert list(objects["object_id"][:3]) == KEPT
    assert (
        objects.loc[objects["object_id"] == "mesh_round_ball", "drop_reason"].item()
        == "too_few_successes"
    )


def test_clouds_open_with_plain_zarr(release, workdir):
    group = zarr.open_group(release / "clouds.zarr", mode="r")
    points, normals = group["points"], group["normals"]
    assert points.shape == normals.shape == (3, 128, 3)
    assert points.chunks == (3, 128, 3) and points.dtype == np.float32  # up to 32 per chunk
    assert list(group["object_row"][:]) == [0, 1, 2]
    assert group.attrs["object_ids"] == KEPT
    with np.load(workdir / "objects" / KEPT[1] / "cloud.npz") as cloud:
        np.testing.assert_array_equal(points[1], cloud["points"])
        np.testing.assert_array_equal(normals[1], cloud["normals"])


def test_each_object_and_split_is_one_row_group_in_experience_order(release):
    objects = pq.read_table(release / "objects.parquet").to_pylist()
    file = pq.ParquetFile(release / "grasps" / "part-00000.parquet")
    expected = []
    for record in objects[:3]:
        for split in ("train", "val", "test"):
            if record[f"n_{split}"]:
                expected.append((record["object_id"], split, record[f"n_{split}"]))
                assert record["grasps_file"] == "grasps/part-00000.parquet"
                assert record[f"grasps_row_group_{split}"] == len(expected) - 1
            else:
                assert record[f"grasps_row_group_{split}"] is None
    assert file.metadata.num_row_groups == len(expected)
    for group, (object_id, split, rows) in enumerate(expected):
        table = file.read_row_group(group, columns=["object_id", "split"])
        assert set(table.column("object_id").to_pylist()) == {object_id}
        assert set(table.column("split").to_pylist()) == {split}
        assert table.num_rows == rows


def test_float_columns_are_byte_stream_split_zstd_without_dictionary(release):
    metadata = pq.ParquetFile(release / "grasps" / "part-00000.parquet").metadata
    row_group = metadata.row_group(0)
    for index in range(row_group.num_columns):
        column = row_group.column(index)
        assert column.compression == "ZSTD"
        if column.physical_type == "FLOAT":
            assert "BYTE_STREAM_SPLIT" in column.encodings, column.path_in_schema
            assert not {"PLAIN_DICTIONARY", "RLE_DICTIONARY"} & set(column.encodings)
    paths = {row_group.column(i).path_in_schema for i in range(row_group.num_columns)}
    assert "joint_angles.list.element" in paths


def test_split_counts_are_exact_per_object(release, release_with_failures):
    fractions = ratio_fractions(SplitRatios())
    for root, stratified in ((release, False), (release_with_failures, True)):
        grasps = pq.read_table(root / "grasps").to_pandas()
        for object_id, rows in grasps.groupby("object_id"):
            counts = tuple((rows["split"] == s).sum() for s in ("train", "val", "test"))
            n_success = int(rows["success"].sum())
            expected = expected_counts(n_success, len(rows) - n_success, fractions, stratified)
            assert counts == expected, object_id
    failures = pq.read_table(release_with_failures / "grasps", columns=["success"])
    assert not all(failures.column("success").to_pylist())
    assert len(_manifest(release_with_failures)["layout"]["grasps"]) > 1


def test_data_card_has_front_matter_statistics_plots_and_a_copy(release):
    text = (release / "data_card.md").read_text()
    yaml = pytest.importorskip("yaml")
    front = yaml.safe_load(text.split("---\n")[1])
    assert front["license"] == "cc-by-4.0" and "robotics" in front["task_categories"]
    assert front["configs"][0]["data_files"] == "grasps/part-*.parquet"
    for section in ("## Motivation", "## Composition", "## Uses", "## Maintenance"):
        assert section in text
    manifest = _manifest(release)
    assert f"| train | {manifest['counts']['grasps']['train']} |" in text
    assert "| boxes | 2 | 2 |" in text
    copy = release.parents[2] / "data_cards" / "testset.md"
    copied = copy.read_text()
    link = next(line for line in copied.splitlines() if line.startswith("![success"))
    target = link[link.index("(") + 1 : -1]
    assert (copy.parent / target).resolve() == (release / "plots" / "success_rate_by_family.png")


def test_two_runs_give_byte_identical_releases(workdir, release, tmp_path):
    again = run_release_stage(workdir, release_config(), tmp_path / "releases", None)
    assert (again.path / "manifest.json").read_bytes() == (release / "manifest.json").read_bytes()
    assert again.content_sha256 == sha256_bytes((release / "manifest.json").read_bytes())
    assert list_files(again.path) == list_files(release)


def test_a_published_version_is_immutable(workdir, release):
    releases, cards = release.parents[1], release.parents[2] / "data_cards"
    before = list_files(release)
    again = run_release_stage(workdir, release_config(), releases, cards)
    assert again.already_published and again.path == release  # identical: idempotent
    assert again.content_sha256 == sha256_bytes((release / "manifest.json").read_bytes())
    other = release_config(split={"seed": 99})
    with pytest.raises(ReleaseExistsError, match="already published with different content"):
        run_release_stage(workdir, other, releases, cards)
    assert list_files(release) == before
    assert [p.name for p in (releases / "testset").iterdir()] == ["1.0.0"]  # no temp left
    with pytest.raises(ReleaseExistsError, match="--force must name a new version"):
        run_release_stage(workdir, release_config(), releases, cards, force_version="1.0.0")
    with pytest.raises(PlanError, match="not a semantic version"):
        run_release_stage(workdir, release_config(), releases, cards, force_version="v2")
    forced = run_release_stage(workdir, release_config(), releases, None, force_version="1.0.1")
    manifest = _manifest(forced.path)
    assert forced.path.name == "1.0.1" and manifest["version"] == "1.0.1"
    assert manifest["pipeline_config"]["release"]["version"] == "1.0.1"
    assert sorted(p.name for p in (releases / "testset").iterdir()) == ["1.0.0", "1.0.1"]


def test_a_failed_build_publishes_nothing_and_leaves_no_temp_folder(object_workdir, tmp_path):
    work = copy_workdir(object_workdir, tmp_path / "work")
    (work / "objects" / "mesh_round_can" / "cloud.npz").unlink()
    with pytest.raises(ReleaseError, match="cloud.npz: cannot read cloud"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)
    assert os.listdir(tmp_path / "releases" / "testset") == []


def test_a_release_that_fails_its_checks_is_not_published(object_workdir, tmp_path):
    import pyarrow as pa

    work = copy_workdir(object_workdir, tmp_path / "work")
    path = trial_path(work, "mesh_round_can")
    table = pq.read_table(path)
    angles = table.column("target_joint_angles").to_pylist()
    angles[0] = [3.0] * 20
    index = table.column_names.index("target_joint_angles")
    table = table.set_column(
        index, table.schema.field(index), pa.array(angles, table.schema.field(index).type)
    )
    pq.write_table(table, path)
    with pytest.raises(ReleaseError, match="fails its checks, nothing published.*outside"):
        run_release_stage(
            work, release_config(split={"include_failures": True}), tmp_path / "r", None
        )
    assert os.listdir(tmp_path / "r" / "testset") == []


def test_trials_of_other_parameters_are_refused(object_workdir, tmp_path):
    work = copy_workdir(object_workdir, tmp_path / "work")
    path = work / "trials" / "trial_params.json"
    other = json.loads(SimParams(timestep_s=0.004).to_json())
    path.write_text(json.dumps({"params": other, "params_sha256": params_sha256(other)}))
    with pytest.raises(TrialsError, match="params_sha256 .* != sha256 of trial_params.json"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)
    partial = {"timestep_s": 0.004}  # not SimParams field by field: nothing could replay it
    path.write_text(json.dumps({"params": partial, "params_sha256": params_sha256(partial)}))
    with pytest.raises(TrialsError, match="'integrator' is a required property"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)
    path.write_text(json.dumps({"params": other, "params_sha256": "0" * 64}))
    with pytest.raises(TrialsError, match="trial_params.json: params do not match their"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)
    path.write_text(json.dumps(partial))
    with pytest.raises(TrialsError, match="'params' is a required property"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)


def test_a_trial_failed_without_a_reason_is_refused(object_workdir, tmp_path):
    """The card counts the unreleased failures by reason and the check holds their sum to
    n_candidates - n_success: a trial file breaking the contract stops the release early,
    naming the trial, instead of failing the card's check."""
    import pyarrow as pa

    work = copy_workdir(object_workdir, tmp_path / "work")
    path = trial_path(work, "mesh_round_can")
    table = pq.read_table(path)
    reasons = table.column("failure_reason").to_pylist()
    row = next(i for i, reason in enumerate(reasons) if reason is not None)
    reasons[row] = None
    index = table.column_names.index("failure_reason")
    field = table.schema.field(index)
    pq.write_table(table.set_column(index, field, pa.array(reasons, field.type)), path)
    grasp = table.column("grasp_id")[row].as_py()
    with pytest.raises(TrialsError, match=f"grasp {grasp}: success False with failure_reason None"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)


def test_nothing_to_release_is_a_clear_error(object_workdir, tmp_path):
    work = copy_workdir(object_workdir, tmp_path / "work", {k: (5, 0.0) for k in CANDIDATES})
    with pytest.raises(PlanError, match="no object passes the filter"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)
    shutil.rmtree(work / "trials")
    with pytest.raises(PlanError, match="no object passes the filter"):
        run_release_stage(work, release_config(), tmp_path / "releases", None)


def test_a_killed_build_leaves_nothing_behind_the_next_build(object_workdir, tmp_path):
    """SIGKILL mid-build leaves its staging folder; the next build of the version removes it."""
    import signal
    import subprocess
    import sys

    from graspdata.atomic import staging_dir

    releases = tmp_path / "releases" / "testset"
    script = (
        "import sys, time; from pathlib import Path; from graspdata.atomic import staging_dir; "
        "p = staging_dir(Path(sys.argv[1]), '0.9.0'); (p / 'half.parquet').write_bytes(b'x'); "
        "print(p, flush=True); time.sleep(60)"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", script, str(releases)], stdout=subprocess.PIPE, text=True
    )
    left = Path(child.stdout.readline().strip())
    live = staging_dir(releases, "1.0.0")  # this process: alive, so kept by later builds
    os.kill(child.pid, signal.SIGKILL)
    child.wait()
    foreign = releases / ".1.0.0.otherhost-1.abc.tmp"
    foreign.mkdir()
    assert left.is_dir()
    work = copy_workdir(object_workdir, tmp_path / "work")
    summary = run_release_stage(work, release_config(), tmp_path / "releases", None)
    assert not left.exists()  # the dead build's folder is gone, though of another version
    assert live.is_dir() and foreign.is_dir()
    assert sorted(p.name for p in releases.iterdir()) == sorted(
        [summary.path.name, live.name, foreign.name]
    )
