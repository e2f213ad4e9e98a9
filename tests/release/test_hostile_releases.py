"""Releases built to break the reader or the checker: each is refused or reported, never a crash."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from graspdata.checks import check_release
from graspdata.release import publish
from graspdata.release.reader import ReleaseFormatError, open_release
from tests.release.corrupt import load_manifest, replace_column, save_manifest

LEGACY = Path(__file__).parents[1] / "data" / "release-format-2.0.0"


@pytest.fixture
def copy(tmp_path: Path) -> Path:
    return Path(shutil.copytree(LEGACY, tmp_path / "release"))


def _refused(root: Path, text: str) -> None:
    with pytest.raises(ReleaseFormatError, match=text):
        open_release(root)
    report = check_release(root)
    assert not report.ok


def test_a_manifest_nested_beyond_reason_is_refused(copy):
    (copy / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    _refused(copy, "not valid JSON")
    assert "not valid JSON" in str(check_release(copy).problems_of("manifest-schema")[0])


def test_a_manifest_that_is_a_folder_is_refused(copy):
    (copy / "manifest.json").unlink()
    (copy / "manifest.json").mkdir()
    _refused(copy, "cannot be read")


def test_an_unreadable_objects_table_is_a_format_error(copy):
    path = copy / "objects.parquet"
    data = bytearray(path.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = b"\0" * 64
    path.write_bytes(bytes(data))
    save_manifest(copy, load_manifest(copy))
    with pytest.raises(ReleaseFormatError, match="objects.parquet"):
        open_release(copy)


def test_an_object_id_that_climbs_out_is_refused(copy):
    manifest = load_manifest(copy)
    evil = "../../../evil_object"
    old = manifest["experience_order"][0]
    manifest["experience_order"][0] = evil
    table = pq.read_table(copy / "objects.parquet")
    ids = [evil if i == old else i for i in table.column("object_id").to_pylist()]
    pq.write_table(replace_column(table, "object_id", ids), copy / "objects.parquet")
    save_manifest(copy, manifest)
    _refused(copy, "experience_order")


def test_a_row_group_past_the_end_is_refused(copy):
    table = pq.read_table(copy / "objects.parquet")
    groups = table.column("grasps_row_group_train").to_pylist()
    groups[0] = 999
    pq.write_table(
        replace_column(table, "grasps_row_group_train", groups), copy / "objects.parquet"
    )
    save_manifest(copy, load_manifest(copy))
    with pytest.raises(ReleaseFormatError, match="999 is not a row group"):
        open_release(copy)


def test_values_of_the_wrong_json_type_break_the_schema(copy):
    manifest = load_manifest(copy)
    manifest["split"]["include_failures"] = "yes"
    save_manifest(copy, manifest)
    _refused(copy, "include_failures")


def test_a_null_hand_still_gets_every_file_hash_checked(copy):
    manifest = load_manifest(copy)
    manifest["hand"] = None
    save_manifest(copy, manifest)
    (copy / "trial_params.json").write_text("{}")  # tampered, hash no longer listed
    report = check_release(copy)
    assert report.status("file-hashes") == "failed"
    assert any(p.file == "trial_params.json" for p in report.problems_of("file-hashes"))


def test_a_format_this_version_cannot_read_is_named(copy):
    manifest = load_manifest(copy)
    manifest.update(kind="grasps", format_version="9.0.0")
    save_manifest(copy, manifest)
    messages = [p.message for p in check_release(copy).problems_of("manifest-schema")]
    assert any("format_version 9.0.0" in m and "cannot be read" in m for m in messages)


def test_losing_a_publish_race_to_identical_content_is_a_success(tmp_path, monkeypatch):
    """Two runs publish the same version at once: the loser finds it identical."""
    target = tmp_path / "releases" / "legacy" / "1.0.0"
    manifest = json.loads((LEGACY / "manifest.json").read_text())
    files = {p: LEGACY / p for p in manifest["files"]}

    def build(root: Path) -> publish.BuiltRelease:
        for relpath, source in files.items():
            if relpath != "data_card.md":
                (root / relpath).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(source, root / relpath)
        core = {k: v for k, v in manifest.items() if k != "files"}
        card = (LEGACY / "data_card.md").read_text()
        return publish.BuiltRelease(core, lambda _prefix: card)

    rename = os.rename

    def racing_rename(source, destination):  # the other run publishes first
        shutil.copytree(source, destination)
        rename(source, source)
        raise FileExistsError(destination)

    monkeypatch.setattr(publish.os, "rename", racing_rename)
    published = publish.publish_release(target, build, verify=False)
    assert published.already_published
    assert not [p for p in target.parent.iterdir() if p.name.startswith(".")]  # staging gone


def _legacy_build(root: Path) -> publish.BuiltRelease:
    """A build step that writes the legacy release's files (its own data card last)."""
    manifest = json.loads((LEGACY / "manifest.json").read_text())
    for relpath in manifest["files"]:
        if relpath != "data_card.md":
            (root / relpath).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(LEGACY / relpath, root / relpath)
    core = {k: v for k, v in manifest.items() if k != "files"}
    card = (LEGACY / "data_card.md").read_text()
    return publish.BuiltRelease(core, lambda _prefix: card)


@pytest.mark.parametrize("inside", ["plots/more", "meshes/extra"])
def test_a_symlinked_folder_in_a_release_is_reported(copy, tmp_path, inside):
    """os.walk lists a folder symlink as a folder and never enters it: it must still fail."""
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "payload.bin").write_bytes(b"not part of the release")
    (copy / inside).symlink_to(outside, target_is_directory=True)
    problems = check_release(copy).problems_of("unlisted-files")
    assert [p.file for p in problems] == [inside]
    assert "a symlink (to " in problems[0].message


def test_a_symlink_is_never_part_of_an_identical_republish(tmp_path):
    target = tmp_path / "releases" / "legacy" / "1.0.0"
    assert not publish.publish_release(target, _legacy_build, verify=False).already_published
    assert publish.publish_release(target, _legacy_build, verify=False).already_published
    (tmp_path / "outside").mkdir()
    (target / "plots" / "more").symlink_to(tmp_path / "outside", target_is_directory=True)
    with pytest.raises(publish.ReleaseExistsError, match="different content"):
        publish.publish_release(target, _legacy_build, verify=False)


def test_a_republish_over_a_changed_release_says_its_files_changed(tmp_path):
    """Same manifest bytes, a file edited after publishing: not "another build's hash"."""
    target = tmp_path / "releases" / "legacy" / "1.0.0"
    publish.publish_release(target, _legacy_build, verify=False)
    with (target / "trial_params.json").open("a") as file:
        file.write(" ")
    with pytest.raises(publish.ReleaseExistsError, match="its files no longer match"):
        publish.publish_release(target, _legacy_build, verify=False)
