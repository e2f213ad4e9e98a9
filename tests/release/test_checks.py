"""``check`` passes a clean release and names every problem of a damaged one."""

from __future__ import annotations

import json
import math

import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.checks import check_release, kind_checks
from graspdata.release.integrity import PARQUET_WRITE
from graspdata.release.kinds import get_kind
from tests.release.corrupt import (
    PART,
    load_manifest,
    object_row_group,
    replace_column,
    rewrite_row_group,
    save_manifest,
)

CHECKS = kind_checks(get_kind("grasps"))


def _messages(report, check):
    return [str(p) for p in report.problems_of(check)]


def test_a_clean_release_passes_every_check(release, release_with_failures):
    for root in (release, release_with_failures):
        report = check_release(root)
        assert report.ok, "\n".join(report.lines())
        assert report.skipped == {}
        assert [c["status"] for c in report.to_json()["checks"]] == ["passed"] * len(CHECKS)


def test_a_flipped_byte_is_named(release_copy):
    path = release_copy / PART
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    report = check_release(release_copy)
    assert not report.ok
    assert any(m.startswith(f"{PART}: sha256 ") for m in _messages(report, "file-hashes"))


def test_a_deleted_file_is_named(release_copy):
    (release_copy / "meshes" / "mesh_round_can" / "hull_000.stl").unlink()
    report = check_release(release_copy)
    assert _messages(report, "files-present") == [
        "meshes/mesh_round_can/hull_000.stl: listed in manifest.json but missing"
    ]
    assert any("mesh_round_can" in m and "hull" in m for m in _messages(report, "assets"))


def test_an_added_file_is_named(release_copy):
    (release_copy / "grasps" / "notes.txt").write_text("extra")
    report = check_release(release_copy)
    assert _messages(report, "unlisted-files") == [
        "grasps/notes.txt: present but not listed in manifest.json"
    ]
    assert any("grasps/notes.txt" in m for m in _messages(report, "counts"))


def test_a_grasp_duplicated_into_another_split_is_named(release_copy):
    moved = {}

    def duplicate(table: pa.Table) -> pa.Table:
        row = table.filter(pa.compute.equal(table.column("split"), "train")).slice(0, 1)
        moved["grasp_id"] = row.column("grasp_id")[0].as_py()
        copy = replace_column(row, "split", ["test"])
        return pa.concat_tables([table, copy])

    rewrite_row_group(release_copy, 0, duplicate)
    report = check_release(release_copy)
    problems = report.problems_of("split-unique")
    assert len(problems) == 1
    assert problems[0].grasp_id == moved["grasp_id"]
    assert problems[0].object_id == "mesh_boxes_flat_box"
    assert "in 2 splits (train and test)" in str(problems[0]) and PART in str(problems[0])
    assert report.problems_of("file-hashes") == []


def test_a_manifest_path_leaving_the_release_is_named(release_copy):
    manifest = load_manifest(release_copy)
    manifest["files"]["../outside.txt"] = {"sha256": "0" * 64, "bytes": 1}
    save_manifest(release_copy, manifest, refresh_files=False)
    report = check_release(release_copy)
    messages = _messages(report, "manifest-paths")
    assert messages == [
        "manifest.json: files['../outside.txt']: path '../outside.txt' has an empty, '.' or "
        "'..' segment (must stay inside the release)"
    ]
    schema = _messages(report, "manifest-schema")
    assert schema == [
        "manifest.json: files: '../outside.txt' breaks the rule: POSIX path relative to the "
        "release folder, no '.', '..' or backslash segments."
    ]
    # the bad entry does not hide the rest: every other check still ran and passed
    assert report.skipped == {}
    assert report.status("split-unique") == "passed" and report.status("file-hashes") == "passed"


def test_an_absolute_layout_path_is_named(release_copy):
    manifest = load_manifest(release_copy)
    manifest["layout"]["clouds"] = "/tmp/clouds.zarr"
    save_manifest(release_copy, manifest)
    messages = _messages(check_release(release_copy), "manifest-paths")
    assert any("layout.clouds" in m and "is absolute" in m for m in messages)


def test_values_that_break_the_hand_and_the_maths_are_named(release_copy):
    def damage(table: pa.Table) -> pa.Table:
        angles = table.column("joint_angles").to_pylist()
        angles[0][3] = angles[0][2] + 0.3  # thumb J3 != J2
        angles[1][5] = 2.5  # index J1 beyond its 1.4835 rad limit
        quaternions = table.column("wrist_quaternion_wxyz").to_pylist()
        quaternions[2] = [1.0, 1.0, 0.0, 0.0]
        depth = table.column("penetration_depth_m").to_pylist()
        depth[3] = math.nan
        table = replace_column(table, "joint_angles", angles)
        table = replace_column(table, "wrist_quaternion_wxyz", quaternions)
        return replace_column(table, "penetration_depth_m", depth)

    group = object_row_group(release_copy, "mesh_boxes_small_box")
    ids = pq.ParquetFile(release_copy / PART).read_row_group(group).column("grasp_id").to_pylist()
    rewrite_row_group(release_copy, group, damage)
    report = check_release(release_copy)
    assert report.problems_of("joint-couplings")[0].grasp_id == ids[0]
    assert "thumb_j3 != 1 × thumb_j2" in str(report.problems_of("joint-couplings")[0])
    limit = report.problems_of("joint-limits")[0]
    assert limit.grasp_id == ids[1] and "index_j1 outside" in limit.message
    assert report.problems_of("quaternions")[0].grasp_id == ids[2]
    assert report.problems_of("finite-values")[0].grasp_id == ids[3]
    assert all(p.object_id == "mesh_boxes_small_box" for p in report.problems_of("quaternions"))


def test_outcome_rules_are_checked(release_copy):
    def damage(table: pa.Table) -> pa.Table:
        reasons = table.column("failure_reason").to_pylist()
        reasons[0] = "no_contact"
        return replace_column(table, "failure_reason", reasons)

    rewrite_row_group(release_copy, 0, damage)
    messages = _messages(check_release(release_copy), "outcomes")
    assert any("success and failure_reason disagree" in m for m in messages)


def test_a_moved_grasp_breaks_the_split_sizes_and_counts(release_copy):
    def move(table: pa.Table) -> pa.Table:
        splits = table.column("split").to_pylist()
        splits[splits.index("train")] = "val"
        return replace_column(table, "split", splits)

    rewrite_row_group(release_copy, 0, move)
    report = check_release(release_copy)
    ratios = report.problems_of("split-ratios")
    assert ratios and ratios[0].object_id == "mesh_boxes_flat_box"
    assert "largest-remainder rule gives" in ratios[0].message
    assert any("counts.grasps.train" in m for m in _messages(report, "counts"))
    assert report.problems_of("grasp-order")


def test_grasps_of_a_dropped_object_and_a_wrong_order_are_named(release_copy):
    manifest = load_manifest(release_copy)
    manifest["experience_order"] = list(reversed(manifest["experience_order"]))
    save_manifest(release_copy, manifest)
    report = check_release(release_copy)
    assert report.problems_of("experience-order")
    assert any("attribute object_ids" in m for m in _messages(report, "clouds"))

    table = pq.read_table(release_copy / "objects.parquet")
    kept = table.column("kept").to_pylist()
    kept[0] = False
    pq.write_table(
        replace_column(table, "kept", kept), release_copy / "objects.parquet", **PARQUET_WRITE
    )
    save_manifest(release_copy, load_manifest(release_copy))
    dropped = check_release(release_copy).problems_of("grasp-objects")
    assert dropped[0].object_id == "mesh_boxes_flat_box"
    assert "dropped object" in dropped[0].message


def test_a_broken_manifest_skips_what_depends_on_it(release_copy):
    (release_copy / "manifest.json").write_text("{not json")
    report = check_release(release_copy)
    assert _messages(report, "manifest-schema")[0].startswith("manifest.json: not valid JSON")
    assert set(report.skipped) == {name for name, _ in CHECKS[1:]}
    (release_copy / "manifest.json").unlink()
    assert _messages(check_release(release_copy), "manifest-schema") == ["manifest.json: missing"]


def test_a_truncated_table_is_reported_not_raised(release_copy):
    path = release_copy / "objects.parquet"
    path.write_bytes(path.read_bytes()[:100])
    save_manifest(release_copy, load_manifest(release_copy))
    report = check_release(release_copy)
    assert any(
        m.startswith("objects.parquet: cannot be checked")
        for m in _messages(report, "table-schemas")
    )
    assert "experience-order" in report.skipped


def test_a_part_with_a_drifted_schema_is_named_and_its_content_checks_skipped(release_copy):
    path = release_copy / PART
    table = pq.read_table(path).drop_columns(["seed"])
    pq.write_table(table, path)
    save_manifest(release_copy, load_manifest(release_copy))
    report = check_release(release_copy)
    assert _messages(report, "table-schemas") == [
        f"{PART}: columns differ from schemas/grasps.schema.json (missing ['seed'], extra [])"
    ]
    assert report.status("quaternions") == "skipped"
    assert report.skipped["counts"] == "a grasp part file is missing or unreadable"


def test_edited_trial_parameters_are_named(release_copy):
    path = release_copy / "trial_params.json"
    payload = json.loads(path.read_text())
    payload["params"]["timestep_s"] = 0.004
    path.write_text(json.dumps(payload))
    save_manifest(release_copy, load_manifest(release_copy))
    assert _messages(check_release(release_copy), "hand") == [
        "trial_params.json: params do not match their params_sha256"
    ]


def test_a_hand_whose_mjcf_sits_in_a_subfolder_checks(release_copy):
    """The hand folder is the manifest's layout.hand, not the MJCF's own folder."""
    from graspdata.hands.spec import load_hand_spec

    manifest = load_manifest(release_copy)
    hand_dir = release_copy / manifest["layout"]["hand"]
    mjcf = release_copy / manifest["hand"]["mjcf"]
    (hand_dir / "mjcf").mkdir()
    mjcf.rename(hand_dir / "mjcf" / mjcf.name)
    metadata = json.loads((hand_dir / "hand.json").read_text())
    metadata["mjcf"] = f"mjcf/{mjcf.name}"
    (hand_dir / "hand.json").write_text(json.dumps(metadata))
    manifest["hand"]["mjcf"] = f"{manifest['layout']['hand']}/mjcf/{mjcf.name}"
    old_sha256 = manifest["hand"]["model_sha256"]
    manifest["hand"]["model_sha256"] = load_hand_spec(hand_dir).model_sha256
    card = release_copy / "data_card.md"  # the card names the model's hash too
    card.write_text(
        card.read_text().replace(old_sha256[:16], manifest["hand"]["model_sha256"][:16])
    )
    save_manifest(release_copy, manifest)
    report = check_release(release_copy)
    assert report.ok, "\n".join(report.lines())


def test_a_card_without_failures_states_a_total_of_none(tmp_path):
    """A release whose kept objects never failed draws the failure table as one row, none 0."""
    from graspdata.checks.card_figures import check_card_figures
    from graspdata.checks.grasp_release import _failure_total
    from graspdata.checks.report import CheckReport

    card = "### Failure reasons (all trials of kept objects)\n\n| reason | trials |\n|---|---|\n"
    (tmp_path / "data_card.md").write_text(card + "| none | 0 |\n\n### Next\n")
    for n_candidates, problems in ((4, []), (5, ["its rows sum to 0, the kept objects'"])):
        objects = {"a": {"kept": True, "n_candidates": n_candidates, "n_success": 4}}
        objects["b"] = {"kept": False, "n_candidates": 9, "n_success": 0}  # not in the table
        report = CheckReport(tmp_path, CHECKS)
        check_card_figures(tmp_path, "data_card.md", _failure_total(objects), report)
        messages = _messages(report, "card-figures")
        assert len(messages) == len(problems)
        assert all(p in m for p, m in zip(problems, messages, strict=True)), messages
