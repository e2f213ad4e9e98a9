"""The split: exact largest-remainder counts, every grasp once, seeded and stable."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pyarrow.parquet as pq
import pytest

from graspdata.config import SplitRatios
from graspdata.release.split import (
    SplitSettings,
    assign_splits,
    expected_counts,
    ratio_fractions,
    split_counts,
    split_table,
)
from graspdata.release.stage import run_split_stage
from graspdata.release.trials import read_trial_params, read_trials
from graspdata.schemas import arrow_schema
from graspdata.workdir import trial_path
from tests.release.conftest import release_config

SIX_TWO_TWO = ratio_fractions(SplitRatios())


@pytest.mark.parametrize(
    ("n", "expected"),
    [
        (0, (0, 0, 0)),
        (1, (1, 0, 0)),
        (2, (1, 1, 0)),
        (3, (2, 1, 0)),
        (5, (3, 1, 1)),
        (7, (4, 2, 1)),
        (10, (6, 2, 2)),
        (11, (7, 2, 2)),
        (278, (167, 56, 55)),
    ],
)
def test_largest_remainder_counts_of_six_two_two(n, expected):
    assert split_counts(n, SIX_TWO_TWO) == expected


@pytest.mark.parametrize("weights", [(6, 2, 2), (8, 1, 1), (1, 1, 1), (7, 0, 3), (0.7, 0.15, 0.15)])
def test_counts_sum_to_n_and_stay_within_one_of_the_quota(weights):
    fractions = ratio_fractions(SplitRatios(train=weights[0], val=weights[1], test=weights[2]))
    for n in range(0, 250):
        counts = split_counts(n, fractions)
        assert sum(counts) == n
        for count, fraction in zip(counts, fractions, strict=True):
            assert abs(count - n * fraction) < 1


def test_decimal_ratios_are_exact():
    decimal = ratio_fractions(SplitRatios(train=0.6, val=0.2, test=0.2))
    assert decimal == (Fraction(3, 5), Fraction(1, 5), Fraction(1, 5)) == SIX_TWO_TWO


def test_stratified_counts_add_the_strata():
    assert expected_counts(7, 3, SIX_TWO_TWO, stratified=True) == (4 + 2, 2 + 1, 1 + 0)
    assert expected_counts(7, 3, SIX_TWO_TWO, stratified=False) == (6, 2, 2)


def test_every_grasp_gets_exactly_one_split_with_the_rule_counts():
    candidates = np.arange(37)
    codes = assign_splits(candidates, np.ones(37, bool), SIX_TWO_TWO, 5, "obj", False)
    assert codes.shape == (37,)
    assert tuple(np.bincount(codes, minlength=3)) == split_counts(37, SIX_TWO_TWO)


def test_assignment_is_seeded_per_object_and_independent_of_row_order():
    candidates = np.arange(50)
    success = np.ones(50, bool)
    first = assign_splits(candidates, success, SIX_TWO_TWO, 5, "obj", False)
    again = assign_splits(candidates, success, SIX_TWO_TWO, 5, "obj", False)
    np.testing.assert_array_equal(first, again)
    shuffled = np.random.default_rng(0).permutation(50)
    moved = assign_splits(candidates[shuffled], success, SIX_TWO_TWO, 5, "obj", False)
    np.testing.assert_array_equal(moved, first[shuffled])
    assert not np.array_equal(
        first, assign_splits(candidates, success, SIX_TWO_TWO, 6, "obj", False)
    )
    assert not np.array_equal(
        first, assign_splits(candidates, success, SIX_TWO_TWO, 5, "other", False)
    )


def test_stratified_assignment_splits_successes_and_failures_separately():
    success = np.array([True] * 13 + [False] * 9)
    codes = assign_splits(np.arange(22), success, SIX_TWO_TWO, 1, "obj", True)
    assert tuple(np.bincount(codes[success], minlength=3)) == split_counts(13, SIX_TWO_TWO)
    assert tuple(np.bincount(codes[~success], minlength=3)) == split_counts(9, SIX_TWO_TWO)


def test_split_table_releases_successes_sorted_by_split_then_candidate(workdir):
    object_id = "mesh_round_can"
    digest = read_trial_params(workdir)["params_sha256"]
    trials = read_trials(trial_path(workdir, object_id), object_id, digest)
    table = split_table(trials, object_id, SplitSettings(SplitRatios(), 3, False))
    assert table.schema.names[:3] == ["grasp_id", "object_id", "split"]
    assert all(table.column("success").to_pylist())
    assert table.num_rows == sum(trials.column("success").to_pylist())
    splits, candidates = table.column("split").to_pylist(), table.column("candidate_index")
    keys = list(zip(splits, candidates.to_pylist(), strict=True))
    order = {"train": 0, "val": 1, "test": 2}
    assert keys == sorted(keys, key=lambda k: (order[k[0]], k[1]))
    with_failures = split_table(trials, object_id, SplitSettings(SplitRatios(), 3, True))
    assert with_failures.num_rows == trials.num_rows


def test_split_stage_writes_the_assignment_the_release_uses(workdir, release, tmp_path):
    import shutil

    work = shutil.copytree(workdir, tmp_path / "work")
    summary = run_split_stage(work, release_config())
    table = pq.read_table(summary.table)
    assert table.schema.equals(arrow_schema("splits"))
    released = pq.read_table(release / "grasps", columns=["grasp_id", "split"])
    assert sorted(
        zip(*table.select(["grasp_id", "split"]).to_pydict().values(), strict=True)
    ) == sorted(zip(*released.to_pydict().values(), strict=True))
    assert sum(summary.per_split.values()) == released.num_rows
