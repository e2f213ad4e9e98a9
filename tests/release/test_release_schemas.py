"""The release's table contracts: derived from each other where they must agree."""

from __future__ import annotations

import jsonschema
import pyarrow.parquet as pq

from graspdata.checks.columns import rule_violations
from graspdata.checks.grasps import SETTLED_COLUMNS, SUCCESS_COLUMNS
from graspdata.schemas import arrow_schema, load_schema, table_problems
from graspdata.workdir import trial_path


def test_grasps_schema_is_the_trials_schema_plus_split():
    trials, grasps = load_schema("trials"), load_schema("grasps")
    names = list(grasps["properties"])
    assert names[2] == "split"
    assert names[:2] + names[3:] == list(trials["properties"])
    for name, spec in trials["properties"].items():
        assert grasps["properties"][name] == spec, name
    assert grasps["allOf"] == trials["allOf"]
    assert arrow_schema("grasps").field("split").nullable is False


def test_release_objects_schema_extends_the_object_table():
    objects, release = load_schema("objects"), load_schema("release-objects")
    names = list(release["properties"])
    assert names[: len(objects["properties"])] == list(objects["properties"])
    for name, spec in objects["properties"].items():
        released = dict(release["properties"][name])
        released.pop("x-since-format", None)  # the release format that added the column
        assert released == spec, name


def test_checker_column_lists_match_the_schema_rules():
    rules = load_schema("trials")["allOf"]
    on_success = set(rules[0]["then"]["properties"]) - {"failure_reason"}
    assert on_success == set(SETTLED_COLUMNS) | set(SUCCESS_COLUMNS)
    assert set(rules[1]["then"]["properties"]) == set(SETTLED_COLUMNS)


def test_synthetic_trials_obey_the_trials_schema_row_by_row(workdir):
    table = pq.read_table(trial_path(workdir, "mesh_boxes_flat_box"))
    assert table.schema.equals(arrow_schema("trials"))
    assert table_problems(table, "trials") == []
    assert rule_violations(table, "trials") == []
    assert not all(table.column("success").to_pylist())


def test_a_row_breaking_the_outcome_rule_fails_the_json_schema(workdir):
    row = next(
        r for r in pq.read_table(trial_path(workdir, "mesh_round_can")).to_pylist() if r["success"]
    )
    row["failure_reason"] = "no_contact"
    validator = jsonschema.Draft202012Validator(load_schema("trials"))
    assert [e.message for e in validator.iter_errors(row)] == ["'no_contact' is not of type 'null'"]
    row.update(failure_reason=None, object_drift_shake_m=None)
    assert not validator.is_valid(row)
    row.update(object_drift_shake_m=0.001, penetration_depth_m=None, penetration_volume_m3=None)
    assert validator.is_valid(row)  # penetration may be off (simulate.penetration = false)


def test_release_objects_table_obeys_its_schema(release):
    table = pq.read_table(release / "objects.parquet")
    assert table_problems(table, "release-objects") == []
