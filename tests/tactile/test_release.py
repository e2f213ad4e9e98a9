"""The seeded test set: a checked release whose labels follow weight and force."""

from __future__ import annotations

import json
import shutil
from collections import defaultdict

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr
from typer.testing import CliRunner

from graspdata.checks import check_release
from graspdata.cli.main import app
from graspdata.executors import InlineExecutor
from graspdata.release.integrity import PARQUET_WRITE
from graspdata.release.manifest import list_files, manifest_bytes
from graspdata.tactile import layout
from graspdata.tactile.run import run_tactile_stage
from tests.tactile.conftest import tactile_config


def _rows(release):
    return pq.read_table(release / layout.TRIALS_TABLE).to_pylist()


def _rate(rows, key):
    totals = defaultdict(lambda: [0, 0])
    for row in rows:
        totals[row[key]][0] += row["success"]
        totals[row[key]][1] += 1
    return {value: ok / n for value, (ok, n) in totals.items()}


def test_the_seeded_set_is_complete_and_passes_graspdata_check(tactile_release):
    rows = _rows(tactile_release)
    assert len(rows) == 2 * 3 * 3 * 3 * 2
    result = CliRunner().invoke(app, ["check", str(tactile_release)])
    assert result.exit_code == 0, result.output
    assert "labels" in result.output and "FAILED" not in result.output
    counts = json.loads((tactile_release / layout.MANIFEST).read_text())["counts"]
    assert counts["trials_per_split"]["test"] == sum(r["split"] == "test" for r in rows)
    assert 0.15 <= counts["trials_per_split"]["test"] / len(rows) <= 0.25  # 80:20 per object


def test_heavier_objects_and_lower_forces_fail_more_often(tactile_release):
    rows = _rows(tactile_release)
    by_weight = _rate(rows, "weight_level")
    by_force = _rate(rows, "force_level")
    assert by_weight["empty"] > by_weight["full"], by_weight
    assert by_force[50] < by_force[150], by_force
    assert 0.1 < np.mean([r["success"] for r in rows]) < 0.9  # both labels occur


def test_the_fill_raises_the_mass_and_lowers_the_centre_of_mass(tactile_release):
    rows = _rows(tactile_release)
    for object_id in {r["object_id"] for r in rows}:
        level = {r["weight_level"]: r for r in rows if r["object_id"] == object_id}
        assert level["empty"]["mass_kg"] == pytest.approx(0.1)
        assert level["empty"]["mass_kg"] < level["half"]["mass_kg"] < level["full"]["mass_kg"]
        assert level["half"]["com_shift_m"] < 0.0  # a half fill sits at the bottom


def test_slip_onset_precedes_the_drop_and_the_displacement_shows_both(tactile_release):
    rows = _rows(tactile_release)
    arrays = zarr.open_group(tactile_release / layout.TRIALS_ZARR, mode="r")
    time_s = np.asarray(arrays["time_s"][:])
    protocol = json.loads((tactile_release / layout.PARAMS_FILE).read_text())["protocol"]
    dropped = [r for r in rows if r["drop_s"] is not None]
    assert dropped
    for row in dropped:
        assert row["slip_onset_s"] < row["drop_s"], row["trial_id"]
        slip = np.asarray(arrays["slip_m"][row["row"]])
        at_drop = int(np.argmin(np.abs(time_s - row["drop_s"])))
        assert slip[at_drop] > protocol["drop_threshold_m"]
        assert slip[at_drop - 1] <= protocol["drop_threshold_m"]


def test_held_objects_rise_with_the_hand_and_touch_the_pads(tactile_release):
    rows = _rows(tactile_release)
    arrays = zarr.open_group(tactile_release / layout.TRIALS_ZARR, mode="r")
    protocol = json.loads((tactile_release / layout.PARAMS_FILE).read_text())["protocol"]
    for row in (r for r in rows if r["success"]):
        rise = np.asarray(arrays["object_rise_m"][row["row"]])
        tactile = np.asarray(arrays["tactile"][row["row"]])
        assert rise[-1] > protocol["lift_height_m"] - protocol["drop_threshold_m"]
        assert tactile[-1].sum() > 0.0 and row["taxels_at_lift"] > 0


def test_a_rerun_reuses_every_trial_and_finds_the_release_published(tactile_run, tmp_path):
    workdir, first = tactile_run
    releases = first.release.path.parent.parent
    again = run_tactile_stage(workdir, tactile_config(), releases, None, InlineExecutor())
    assert all(o.cache_hit for o in again.trials.outcomes)
    assert again.release.already_published
    assert again.release.content_sha256 == first.release.content_sha256


def test_a_changed_label_or_array_fails_the_checks(tactile_release, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(tactile_release, broken)
    table = pq.read_table(broken / layout.TRIALS_TABLE)
    success = table.column("success").to_pylist()
    flip = success.index(False)
    success[flip] = True
    reasons = table.column("failure_reason").to_pylist()
    reasons[flip] = None
    drops = table.column("drop_s").to_pylist()
    drops[flip] = None
    for name, values in (("success", success), ("failure_reason", reasons), ("drop_s", drops)):
        index = table.schema.get_field_index(name)
        table = table.set_column(
            index, table.schema.field(name), pa.array(values, table.schema.field(name).type)
        )
    pq.write_table(table, broken / layout.TRIALS_TABLE, **PARQUET_WRITE)
    group = zarr.open_group(broken / layout.TRIALS_ZARR, mode="r+")
    group["tactile"][0, 0, 0] = np.nan
    manifest = json.loads((broken / layout.MANIFEST).read_text())
    manifest["files"] = list_files(broken)  # re-sign, so only the content checks can object
    (broken / layout.MANIFEST).write_bytes(manifest_bytes(manifest))
    report = check_release(broken)
    failed = {p.check for p in report.problems}
    assert {"labels", "counts", "finite-values"} <= failed, report.lines()


def test_the_card_states_the_protocol_that_ran(tactile_release):
    card = (tactile_release / layout.DATA_CARD).read_text()
    assert "waits 0.5 s" in card  # the test protocol's wait_s, not the default's 1 s
