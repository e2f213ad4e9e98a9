"""The dataset commands as a user drives them."""

from __future__ import annotations

import json
import shutil

from typer.testing import CliRunner

from graspdata.checks import check_release, kind_checks
from graspdata.cli.main import app
from graspdata.release.kinds import get_kind
from tests.release.corrupt import PART

runner = CliRunner()


def _invoke(*args: str):
    return runner.invoke(app, ["--quiet", *args], catch_exceptions=False)


def test_every_dataset_command_has_help():
    for command in (
        ["filter"],
        ["split"],
        ["release"],
        ["check"],
        ["diff"],
        ["export", "hdf5"],
        ["import", "hdf5"],
    ):
        result = runner.invoke(app, [*command, "--help"])
        assert result.exit_code == 0, command
        assert "Usage" in result.output


def test_filter_split_release_check_export_import_diff(workdir, tmp_path):
    work = shutil.copytree(workdir, tmp_path / "work")
    filtered = _invoke("filter", "-w", str(work), "--min-successes", "12")
    assert filtered.exit_code == 0, filtered.output
    assert "kept 2 of 4 objects" in filtered.output
    assert "too_few_successes" in filtered.output and "mesh_round_ball" in filtered.output
    sticky = json.loads(_invoke("filter", "-w", str(work), "--json").output)
    assert len(sticky["kept"]) == 2  # the workdir keeps the last filter's settings
    as_json = json.loads(
        _invoke("filter", "-w", str(work), "--min-successes", "1", "--json").output
    )
    assert as_json["kept"] == ["mesh_boxes_flat_box", "mesh_boxes_small_box", "mesh_round_can"]

    split = _invoke("split", "-w", str(work), "--ratios", "8:1:1", "--include-failures")
    assert split.exit_code == 0, split.output
    assert "3 objects: train" in split.output and (work / "dataset" / "splits.parquet").is_file()

    releases, cards = tmp_path / "releases", tmp_path / "cards"
    args = ["-w", str(work), "--releases", str(releases), "--data-cards", str(cards)]
    published = _invoke("release", *args, "--name", "cli", "--version", "0.1.0")
    assert published.exit_code == 0, published.output
    assert "published" in published.output and "content sha256" in published.output
    release = releases / "cli" / "0.1.0"
    assert (cards / "cli.md").is_file()

    again = _invoke("release", *args, "--name", "cli", "--version", "0.1.0")
    assert again.exit_code == 0 and "already published, identical" in again.output
    other = tmp_path / "other.toml"
    other.write_text('[pipeline]\nname = "x"\nstages = ["release"]\n[release]\n[split]\nseed = 7\n')
    refused = _invoke("release", *args, "-c", str(other), "--name", "cli", "--version", "0.1.0")
    assert refused.exit_code == 2 and "but the release config says" in refused.output
    assert _invoke("split", "-w", str(work), "--seed", "7").exit_code == 0
    changed = _invoke("release", *args, "--name", "cli", "--version", "0.1.0")
    assert changed.exit_code == 1 and "different content" in changed.output
    forced = _invoke("release", *args, "--name", "cli", "--version", "0.1.0", "--force", "0.2.0")
    assert forced.exit_code == 0, forced.output

    checked = _invoke("check", str(release))
    assert checked.exit_code == 0 and f"{release}: ok" in checked.output
    report = json.loads(_invoke("check", str(release), "--json").output)
    names = [name for name, _ in kind_checks(get_kind("grasps"))]
    assert report["ok"] is True and [c["name"] for c in report["checks"]] == names

    exported = _invoke("export", "hdf5", str(release), str(tmp_path / "h5"))
    assert exported.exit_code == 0 and "wrote 3 files" in exported.output
    imported = _invoke("import", "hdf5", str(tmp_path / "h5"), str(tmp_path / "back.parquet"))
    assert imported.exit_code == 0 and "from 3 files" in imported.output

    same = _invoke("diff", str(release), str(release))
    assert same.exit_code == 0 and "identical" in same.output
    changed = _invoke("diff", str(release), str(releases / "cli" / "0.2.0"), "--json")
    assert changed.exit_code == 1
    assert json.loads(changed.output)["manifest"][0]["key"].startswith("pipeline_config")


def test_check_exits_non_zero_and_names_the_damage(release, tmp_path):
    copy = shutil.copytree(release, tmp_path / "r")
    (copy / PART).write_bytes(b"broken")
    result = _invoke("check", str(copy))
    assert result.exit_code == 1
    assert f"{PART}: 6 bytes, manifest.json says" in result.output
    data = json.loads(_invoke("check", str(copy), "--json").output)
    failed = {c["name"] for c in data["checks"] if c["status"] == "failed"}
    assert {"file-hashes", "table-schemas"} <= failed
    assert _invoke("check", str(tmp_path / "missing")).exit_code == 2


def test_bad_options_are_one_line_errors(workdir, tmp_path):
    bad_ratio = _invoke("split", "-w", str(workdir), "--ratios", "6:2")
    assert bad_ratio.exit_code == 2 and "expected TRAIN:VAL:TEST" in bad_ratio.output
    bad_yield = _invoke("filter", "-w", str(workdir), "--min-yield", "1.5")
    assert bad_yield.exit_code == 2 and "filter.min_yield" in bad_yield.output
    bad_version = _invoke(
        "release", "-w", str(workdir), "--version", "one", "--releases", str(tmp_path)
    )
    assert bad_version.exit_code == 2 and "release.version" in bad_version.output
    no_objects = _invoke("filter", "-w", str(tmp_path / "empty"))
    assert no_objects.exit_code == 2 and "no such workdir" in no_objects.output
    assert not (tmp_path / "empty").exists()  # a failed command creates no workdir


def test_export_refuses_to_write_into_a_release(release_copy):
    before = sorted(p.relative_to(release_copy) for p in release_copy.rglob("*"))
    for args in (
        ("export", "hdf5", str(release_copy), str(release_copy / "exported")),
        ("export", "hdf5", str(release_copy), str(release_copy / "plots")),
        ("import", "hdf5", str(release_copy), str(release_copy / "grasps" / "x.parquet")),
        ("evaluate", str(release_copy / "none.parquet"), "--objects", str(release_copy),
         "--out", str(release_copy / "eval")),
        ("show", "grasp", "any-000000", "--from", str(release_copy),
         "--png", str(release_copy / "plots" / "penetration_depth.png")),
    ):  # fmt: skip
        result = _invoke(*args)
        assert result.exit_code == 2, result.output
        assert "inside the release" in result.output and "never changes" in result.output
    assert sorted(p.relative_to(release_copy) for p in release_copy.rglob("*")) == before
    assert check_release(release_copy).ok
