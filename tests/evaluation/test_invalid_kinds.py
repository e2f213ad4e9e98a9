"""Invalid rows counted by the kind of their reason: each reason holds the row's values."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import graspdata
from graspdata.evaluation import predictions as preds
from tests.evaluation.conftest import SUCCESS_COLUMNS

LOWER, UPPER = np.full(3, -1.0), np.full(3, 1.0)
REACH = {"obj": preds.WristReach(0.1, 0.2, 0.04)}
GOOD = {
    "object_id": "obj",
    "wrist_translation": [0.1, 0.0, 0.0],
    "wrist_quaternion_wxyz": [1.0, 0.0, 0.0, 0.0],
    "joint_angles": [0.0, 0.0, 0.0],
}


def _reason(**changed: object) -> str:
    checked, reason = preds.check_row({**GOOD, **changed}, {"obj"}, LOWER, UPPER, REACH)
    assert checked is None and reason is not None, changed
    return reason


def test_every_reason_has_a_kind_without_its_values():
    reasons = {
        "unknown object": _reason(object_id="other"),
        "wrist_translation: missing": _reason(wrist_translation=None),
        "joint_angles: not numbers": _reason(joint_angles=["a", "b", "c"]),
        "joint_angles: wrong number of values": _reason(joint_angles=[0.0]),
        "wrist_quaternion_wxyz: NaN or Inf": _reason(wrist_quaternion_wxyz=[np.nan, 0, 0, 1]),
        "wrist_translation: beyond float32's range": _reason(wrist_translation=[1e39, 0, 0]),
        "wrist_translation: too far from the object": _reason(wrist_translation=[50.0, 0, 0]),
        "wrist_quaternion_wxyz: norm not within 1e-3 of 1": _reason(
            wrist_quaternion_wxyz=[0.5, 0, 0, 0]
        ),
        "joint_angles: outside the hand's limits": _reason(joint_angles=[0.0, 1.5, 0.0]),
        "grasp_index: not a non-negative integer": preds.grasp_indices(
            pa.table({"grasp_index": [-1]}), ["m"], ["obj"], {}
        )[0],
        "duplicate grasp_index": preds.duplicate_reason(3, 0),
    }
    for kind, reason in reasons.items():
        assert preds.invalid_kind(reason) == kind, reason
    # other values, the same kind; a reason of no known form is its own
    assert preds.invalid_kind(_reason(wrist_translation=[0.0, -7.5, 1.0])) == (
        "wrist_translation: too far from the object"
    )
    assert preds.invalid_kind("something new") == "something new"


def test_the_report_counts_invalid_rows_by_kind_with_one_example(release, successes, tmp_path):
    """A diverged model's rows each have their own reason (a distance, a norm): the report
    listed one line per row. It lists one per kind, with the count and the first row."""
    good = successes.slice(0, 1).select(SUCCESS_COLUMNS).to_pylist()[0]
    far = [{**good, "wrist_translation": [1.0 + k, 0.0, 0.0]} for k in range(30)]  # 30 distances
    quaternions = [
        {**good, "wrist_quaternion_wxyz": [0.5 + 0.01 * k, 0.0, 0.0, 0.0]} for k in range(12)
    ]
    rows = [row for pair in zip(far[:12], quaternions, strict=True) for row in pair] + far[12:]
    path = tmp_path / "diverged.parquet"
    pq.write_table(pa.Table.from_pylist(rows), path)
    report = graspdata.evaluate(path, release, tmp_path / "out", workers=1)
    outcomes = pq.read_table(report.outcomes_path).to_pylist()
    assert len({r["invalid_reason"] for r in outcomes}) == len(rows)  # per row, as before
    assert outcomes[1]["invalid_reason"] == (
        "wrist_quaternion_wxyz: norm 0.5, not within 1e-3 of 1"
    )
    kinds = report.summary["methods"]["diverged"]["invalid_kinds"]
    assert kinds == {
        "wrist_translation: too far from the object": {
            "grasps": 30,
            "example_row": 0,
            "example": outcomes[0]["invalid_reason"],
        },
        "wrist_quaternion_wxyz: norm not within 1e-3 of 1": {
            "grasps": 12,
            "example_row": 1,
            "example": outcomes[1]["invalid_reason"],
        },
    }
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["methods"]["diverged"]["invalid_kinds"] == kinds
    text = (tmp_path / "out" / "report.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("| wrist_")]
    far_reason = outcomes[0]["invalid_reason"]
    assert table == [
        f"| wrist_translation: too far from the object | 30 | row 0: {far_reason} |",
        "| wrist_quaternion_wxyz: norm not within 1e-3 of 1 | 12 | row 1: "
        "wrist_quaternion_wxyz: norm 0.5, not within 1e-3 of 1 |",
    ]
    assert "| invalid input | grasps | first (row: reason) |" in text
