"""open_release: validation, refusal of unsafe paths, experiences and map-style datasets."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from torch.utils.data import DataLoader

import graspdata
from graspdata.atomic import sha256_file
from graspdata.stream import ExperienceStream, ReleaseFormatError, collate_grasps, open_release


@pytest.fixture
def copy(release_path: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(release_path, tmp_path / "release"))


def _edit_manifest(root: Path, edit) -> None:
    manifest = json.loads((root / "manifest.json").read_text())
    edit(manifest)
    (root / "manifest.json").write_text(json.dumps(manifest))


def test_experiences_follow_the_manifest_order(release):
    order = release.manifest.experience_order
    experiences = release.experiences()
    assert [e.object_id for e in experiences] == order
    assert [e.index for e in experiences] == list(range(len(order)))
    assert release.objects.num_rows == len(order)  # every object of the fixture is kept
    for experience, row in zip(experiences, release.objects.to_pylist(), strict=True):
        assert experience.points.shape == (release.points_per_cloud, 3)
        assert experience.points.dtype == np.float32
        assert np.allclose(np.linalg.norm(experience.normals, axis=1), 1.0, atol=1e-4)
        assert experience.num_grasps("train") == row["n_train"] > 0
        table = experience.read_grasps(["object_id", "split"])
        assert set(table.column("object_id").to_pylist()) == {experience.object_id}
        assert table.column("split").to_pylist().count("val") == row["n_val"]
    with pytest.raises(ValueError, match="split"):
        experiences[0].num_grasps("training")


def test_open_release_is_exported_lazily_without_importing_torch():
    code = (
        "import sys, graspdata; assert 'torch' not in sys.modules; "
        "from graspdata.stream import open_release; assert graspdata.open_release is open_release"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert graspdata.open_release is open_release
    with pytest.raises(AttributeError):
        graspdata.no_such_name  # noqa: B018


def test_a_broken_manifest_is_refused(copy):
    _edit_manifest(copy, lambda m: m.pop("experience_order"))
    with pytest.raises(ReleaseFormatError, match="manifest.schema.json.*experience_order"):
        open_release(copy)


def test_a_manifest_path_out_of_the_release_is_refused(copy):
    _edit_manifest(copy, lambda m: m["layout"].update(objects="../objects.parquet"))
    with pytest.raises(ReleaseFormatError, match="layout/objects"):
        open_release(copy)


def test_a_part_file_linked_out_of_the_release_is_refused(copy, tmp_path):
    part = copy / "grasps" / "part-00000.parquet"
    outside = tmp_path / "elsewhere.parquet"
    shutil.copyfile(part, outside)
    part.unlink()
    os.symlink(outside, part)
    with pytest.raises(ReleaseFormatError, match="resolves outside the release"):
        open_release(copy)


def test_a_grasps_file_that_is_not_a_manifest_part_is_refused(copy):
    table = pq.read_table(copy / "objects.parquet")
    files = table.column("grasps_file").to_pylist()
    files[1] = "grasps/part-00009.parquet"
    index = table.schema.get_field_index("grasps_file")
    table = table.set_column(index, table.schema.field(index), [files])
    pq.write_table(table, copy / "objects.parquet")
    path = copy / "objects.parquet"
    entry = {"sha256": sha256_file(path), "bytes": path.stat().st_size}
    _edit_manifest(copy, lambda m: m["files"].update({"objects.parquet": entry}))
    with pytest.raises(ReleaseFormatError, match="not a manifest grasp part"):
        open_release(copy)


@pytest.mark.parametrize("version", ["1.0.0", "4.0.0"])
def test_another_major_format_is_refused(copy, version):
    _edit_manifest(copy, lambda m: m.update(format_version=version))
    with pytest.raises(ReleaseFormatError, match=f"format_version {version} cannot be read"):
        open_release(copy)


def test_a_row_group_for_an_empty_split_is_refused(copy):
    table = pq.read_table(copy / "objects.parquet")
    groups = table.column("grasps_row_group_val").to_pylist()
    sizes = table.column("n_val").to_pylist()
    sizes[0] = 0
    table = table.set_column(
        table.column_names.index("n_val"), "n_val", pa.array(sizes, pa.int32())
    )
    pq.write_table(table, copy / "objects.parquet")
    size, digest = (copy / "objects.parquet").stat().st_size, sha256_file(copy / "objects.parquet")
    _edit_manifest(
        copy, lambda m: m["files"].update({"objects.parquet": {"bytes": size, "sha256": digest}})
    )
    match = f"val has 0 grasps but grasps_row_group_val is {groups[0]}"
    with pytest.raises(ReleaseFormatError, match=match):
        open_release(copy)


def test_missing_or_truncated_files_are_refused(copy, tmp_path):
    with pytest.raises(ReleaseFormatError, match="missing"):
        open_release(tmp_path)
    part = copy / "grasps" / "part-00001.parquet"
    part.write_bytes(part.read_bytes()[:-10])
    with pytest.raises(ReleaseFormatError, match="bytes, manifest.json says"):
        open_release(copy)


def test_hashes_are_verified_on_request(copy):
    part = copy / "grasps" / "part-00000.parquet"
    data = bytearray(part.read_bytes())
    data[len(data) // 2] ^= 0xFF  # same size, other content
    part.write_bytes(bytes(data))
    open_release(copy)  # sizes only: not noticed
    with pytest.raises(ReleaseFormatError, match="sha256"):
        open_release(copy, verify_hashes=True)


def _flip_bit(path: Path, position: int | None = None) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2 if position is None else position] ^= 0x01  # the size stays
    path.write_bytes(bytes(data))


def test_a_damaged_page_fails_its_read_by_its_checksum_naming_the_file(copy):
    part = copy / "grasps" / "part-00000.parquet"
    row_group = pq.read_metadata(part).row_group(0)
    names = [row_group.column(i).path_in_schema for i in range(row_group.num_columns)]
    column = row_group.column(names.index("wrist_translation.list.element"))
    _flip_bit(part, column.data_page_offset + column.total_compressed_size // 2)
    with pytest.raises(ReleaseFormatError, match=r"part-00000.parquet: data of .* cannot be read"):
        list(ExperienceStream(copy, batch_size=64, shuffle=False))
    experience = open_release(copy).experiences()[0]
    with pytest.raises(ReleaseFormatError, match=r"part-00000.parquet: data of .* cannot be read"):
        experience.read_grasps()


def test_every_zarr_array_checksums_its_chunks(copy):
    for meta in (copy / "clouds.zarr").rglob("zarr.json"):
        payload = json.loads(meta.read_text())
        if payload["node_type"] == "array":
            assert [c["name"] for c in payload["codecs"]][-1] == "crc32c", meta


def test_a_damaged_cloud_chunk_fails_its_read_by_its_checksum(copy):
    chunk = next(
        p
        for p in sorted((copy / "clouds.zarr" / "points").rglob("*"))
        if p.is_file() and p.name != "zarr.json"
    )
    _flip_bit(chunk)
    experience = open_release(copy).experiences()[0]
    with pytest.raises(ReleaseFormatError, match=r"clouds.zarr: data of .* damaged"):
        _ = experience.points
    with pytest.raises(ReleaseFormatError, match=r"clouds.zarr: data of .* damaged"):
        list(ExperienceStream(copy, batch_size=64, clouds="per_sample"))


def test_experience_dataset_is_map_style_and_shares_one_cloud(release):
    experience = release.experiences()[1]
    dataset = experience.dataset("val")
    assert len(dataset) == experience.num_grasps("val")
    table = experience.read_grasps(["grasp_id", "split", "joint_angles"])
    val = [i for i, s in enumerate(table.column("split").to_pylist()) if s == "val"]
    assert [dataset[i]["grasp_id"] for i in range(len(dataset))] == [
        table.column("grasp_id")[i].as_py() for i in val
    ]
    item = dataset[-1]
    assert np.allclose(item["joint_angles"].numpy(), table.column("joint_angles")[val[-1]].as_py())
    assert item["experience"] == 1 and item["object_id"] == experience.object_id
    assert np.array_equal(item["points"].numpy(), experience.points)
    kept = item["wrist_translation"].clone()
    item["wrist_translation"] *= 100.0  # a trainer's in-place change stays in its item
    assert torch.equal(dataset[-1]["wrist_translation"], kept)
    with pytest.raises(IndexError):
        dataset[len(dataset)]
    loader = DataLoader(dataset, batch_size=4, collate_fn=collate_grasps, num_workers=2)
    batches = list(loader)
    assert sum(len(b["grasp_id"]) for b in batches) == len(dataset)
    assert all(b["points"].shape[0] == 1 for b in batches)  # the cloud once per batch
