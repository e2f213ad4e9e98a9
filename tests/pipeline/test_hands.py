"""Every hand in the registry runs the whole grasp pipeline and gives a checked release."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from graspdata.checks import check_release
from graspdata.cli.main import app
from graspdata.config import load_config, parse_config
from graspdata.hands import available_hands, get_hand
from graspdata.pipeline import run_pipeline
from graspdata.resources import pipeline_path
from graspdata.stream import ExperienceStream
from tests.pipeline.conftest import with_stages
from tests.pipeline.tiny import tiny_config


def _run(config, tmp_path: Path, workers: int = 1):
    return run_pipeline(
        config,
        tmp_path / "work",
        workers=workers,
        show_progress=False,
        releases_dir=tmp_path / "releases",
        data_cards_dir=None,
    )


def _assert_release_is_the_hands(release: Path, hand_name: str) -> None:
    hand = get_hand(hand_name)
    manifest = json.loads((release / "manifest.json").read_text())
    assert manifest["hand"]["name"] == hand_name
    assert manifest["hand"]["joint_names"] == list(hand.joint_names)
    assert manifest["hand"]["model_sha256"] == hand.model_sha256
    report = check_release(release)
    assert report.ok, report
    batch = next(iter(ExperienceStream(release, "train", shuffle=False, batch_size=4)))
    assert batch["joint_angles"].shape[1] == hand.n_joints
    grasp_id = pq.read_table(sorted(release.glob("grasps/*.parquet"))[0]).column("grasp_id")[0]
    replayed = CliRunner().invoke(app, ["replay", str(release), grasp_id.as_py()])
    assert replayed.exit_code == 0 and "reproduced" in replayed.output, replayed.output


@pytest.mark.parametrize("hand_name", available_hands())
def test_the_tiny_pipeline_runs_for_every_hand(hand_name, tiny_meshes, tmp_path):
    data = tiny_config(tiny_meshes, candidates=24)
    data["sample"].update(hand=hand_name, aim_offset_m=0.05)
    summary = _run(parse_config(data), tmp_path)
    assert summary.simulate.n_success > 0 and not summary.simulate.failures
    _assert_release_is_the_hands(summary.release.path, hand_name)
    _assert_released_grasps_evaluate(summary.release.path, tmp_path)


def _assert_released_grasps_evaluate(release: Path, tmp_path: Path) -> None:
    """The released grasps, given back as a model's predictions, hold again in evaluation."""
    columns = ["object_id", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles"]
    grasps = pa.concat_tables(
        pq.read_table(path, columns=columns) for path in sorted(release.glob("grasps/*.parquet"))
    )
    pq.write_table(grasps, tmp_path / "predictions.parquet")
    args = ["evaluate", str(tmp_path / "predictions.parquet"), "--objects", str(release)]
    result = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "evaluation")])
    assert result.exit_code == 0, result.output
    outcomes = pq.read_table(tmp_path / "evaluation" / "outcomes.parquet")
    assert outcomes.num_rows == grasps.num_rows
    assert sum(outcomes.column("success").to_pylist()) >= 0.8 * grasps.num_rows


def test_simulate_takes_the_hand_the_candidates_were_sampled_for(tiny_meshes, tmp_path):
    data = tiny_config(tiny_meshes, candidates=4)
    data["sample"]["hand"] = "shadow"
    _run(with_stages(parse_config(data), ["objects", "sample"]), tmp_path)
    work = str(tmp_path / "work")
    wrong = CliRunner().invoke(app, ["simulate", "-w", work, "--hand", "dlr_hit_2"])
    assert wrong.exit_code != 0 and "sampled for ['shadow']" in wrong.output
    result = CliRunner().invoke(app, ["simulate", "-w", work, "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "12 trials" in result.output


def test_a_hand_without_touch_sensors_stops_the_tactile_stage_clearly(tmp_path):
    config = load_config(pipeline_path("quickstart"))
    data = config.resolved()
    data["tactile"]["hand"] = "shadow"
    data["pipeline"]["stages"] = ["tactile"]
    with pytest.raises(ValueError, match="'shadow' has no touch sensors"):
        _run(parse_config(data), tmp_path)


@pytest.mark.slow
def test_the_quickstart_sized_pipeline_runs_for_the_second_hand(tmp_path):
    """The Shadow quickstart at full size (the DLR/HIT quickstart is CI's main job, whose
    releases `graspdata check` verifies after the tests)."""
    config = load_config(pipeline_path("quickstart-shadow"))
    summary = _run(config, tmp_path, workers=2)
    assert summary.simulate.n_trials == 2400 and not summary.simulate.failures
    assert summary.simulate.n_success / summary.simulate.n_trials > 0.1
    _assert_release_is_the_hands(summary.release.path, "shadow")
