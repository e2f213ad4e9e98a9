"""Reading one experience's split: row-group statistics, the fallback, and string widening."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from graspdata.stream.columns import (
    read_grasp_arrays,
    row_group_holds_only,
    w_nonnegative,
    widen_ascii,
)

N_JOINTS = 3


def _table(splits: list[str], success: list[bool]) -> pa.Table:
    n = len(splits)
    return pa.table(
        {
            "grasp_id": [f"obj-{i:06d}" for i in range(n)],
            "split": splits,
            "success": success,
            "wrist_translation": pa.array(
                [[float(i), 0.0, 0.0] for i in range(n)], pa.list_(pa.float32(), 3)
            ),
            "wrist_quaternion_wxyz": pa.array(
                [[1.0, 0.0, 0.0, 0.0]] * n, pa.list_(pa.float32(), 4)
            ),
            "joint_angles": pa.array(
                [[0.1 * i] * N_JOINTS for i in range(n)], pa.list_(pa.float32())
            ),
        }
    )


def _write(path: Path, groups: list[pa.Table]) -> pq.ParquetFile:
    with pq.ParquetWriter(path, groups[0].schema) as writer:
        for table in groups:
            writer.write_table(table, row_group_size=table.num_rows)
    return pq.ParquetFile(path)


def test_statistics_vouch_for_a_single_split_row_group(tmp_path):
    file = _write(
        tmp_path / "part.parquet",
        [_table(["train"] * 3, [True] * 3), _table(["train", "val"], [True, True])],
    )
    assert row_group_holds_only(file, 0, "split", "train")
    assert not row_group_holds_only(file, 0, "split", "val")
    assert not row_group_holds_only(file, 1, "split", "train")  # mixed: cannot vouch


def test_a_mixed_row_group_is_filtered_by_its_split_column(tmp_path):
    file = _write(
        tmp_path / "part.parquet",
        [_table(["train", "val", "train", "val"], [True, True, False, True])],
    )
    val = read_grasp_arrays(file, 0, "val", only_successful=True, n_joints=N_JOINTS)
    assert val.grasp_id.tolist() == ["obj-000001", "obj-000003"]
    train = read_grasp_arrays(file, 0, "train", only_successful=False, n_joints=N_JOINTS)
    assert train.grasp_id.tolist() == ["obj-000000", "obj-000002"]
    np.testing.assert_array_equal(train.wrist_translation[:, 0], [0.0, 2.0])


def test_a_vouched_row_group_skips_the_split_column_and_selects_successes(tmp_path):
    file = _write(tmp_path / "part.parquet", [_table(["test"] * 3, [True, False, True])])
    arrays = read_grasp_arrays(file, 0, "test", only_successful=True, n_joints=N_JOINTS)
    assert arrays.grasp_id.tolist() == ["obj-000000", "obj-000002"]
    assert arrays.joint_angles.shape == (2, N_JOINTS)
    empty = read_grasp_arrays(file, None, "val", only_successful=True, n_joints=N_JOINTS)
    assert len(empty) == 0


@pytest.mark.parametrize(
    "values", [[b"ycbl_025_mug-000001", b"ycbl_025_mug-000002"], [b"a", b"bc"], []]
)
def test_widening_ascii_equals_numpy_decoding(values):
    array = np.array(values, dtype="S19" if values else "S1")
    widened = widen_ascii(array)
    assert widened.dtype.kind == "U"
    assert widened.tolist() == array.astype(str).tolist()


def test_non_ascii_bytes_are_decoded_as_utf8():
    array = np.array(["é-1".encode()], dtype="S4")
    assert widen_ascii(array).tolist() == ["é-1"]


def test_samples_come_with_w_nonnegative_as_the_sampler_and_the_rotation_give_them():
    quaternions = np.array([[-0.5, 0.5, -0.5, 0.5], [0.6, 0.0, 0.8, 0.0]], dtype=np.float32)
    canonical = w_nonnegative(quaternions)
    assert canonical.dtype == np.float32
    assert np.array_equal(canonical, np.array([[0.5, -0.5, 0.5, -0.5], quaternions[1]], np.float32))
