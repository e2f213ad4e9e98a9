"""``graspdata run`` with the tactile stage, from meshes on disk to a checked release."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from graspdata.checks import check_release
from graspdata.cli.main import app
from graspdata.config import load_config
from graspdata.resources import pipeline_path
from graspdata.runs.status import workdir_status
from tests.tactile.conftest import OBJECT_IDS, build_container_workdir


def test_the_seed_002_config_is_full_size():
    config = load_config(pipeline_path("visual-tactile"))
    section = config.tactile
    assert config.pipeline.stages == ["objects", "tactile"]
    assert (
        len(section.weight_levels) == len(section.force_levels_ma) == len(section.directions) == 3
    )
    assert section.max_objects == 10 and section.trials_per_condition == 10
    assert section.test_fraction == pytest.approx(0.2)  # seed 002: 80:20


def test_graspdata_run_simulates_publishes_and_checks(tmp_path):
    build_container_workdir(tmp_path)  # the meshes; the run builds its own objects
    config = tmp_path / "tactile.toml"
    meshes = tmp_path / "meshes"
    config.write_text(
        f"""
[pipeline]
name = "tinytactile"
stages = ["objects", "tactile"]

[[objects.sets]]
source = "mesh-dir"
path = "{meshes}"

[objects.processing]
point_count = 256

[tactile]
object_ids = {list(OBJECT_IDS)}
weight_levels = {{ empty = 0.0, full = 1.0 }}
force_levels_ma = [50, 150]
directions = ["back"]
trials_per_condition = 1
empty_mass_kg = 0.1

[tactile.protocol]
image_width_px = 32
image_height_px = 24
"""
    )
    releases = tmp_path / "releases"
    args = ["run", str(config), "-w", str(tmp_path / "w"), "-j", "1"]
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path)
        result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    release = releases / "tinytactile-tactile" / "1.0.0"
    report = check_release(release)
    assert report.ok, report.lines()
    assert "tactile" in result.output
    statuses = {s.stage: s for s in workdir_status(tmp_path / "w", releases)}
    assert set(statuses) == {"objects", "tactile"}
    jobs = len(OBJECT_IDS) * 2  # objects x weight levels
    assert (statuses["tactile"].state, statuses["tactile"].detail) == (
        "done",
        f"jobs {jobs}/{jobs}",
    )
    elsewhere = {s.stage: s for s in workdir_status(tmp_path / "w", tmp_path / "other")}
    assert elsewhere["tactile"].state == "pending"  # simulated, but not published there
    assert elsewhere["tactile"].detail.endswith("not published")
    assert (elsewhere["tactile"].done, elsewhere["tactile"].pending) == (0, jobs)

    # a job whose shard cannot be written fails as a task: reported, not a traceback
    (shard,) = [p for p in (tmp_path / "w" / "tactile").rglob("*__empty.npz")][:1]
    shard.unlink()
    shard.with_suffix(".parquet").unlink()
    shard.mkdir()
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path)
        failed = CliRunner().invoke(app, args)
    assert failed.exit_code == 1, failed.output
    assert "Traceback" not in failed.output and "incomplete: tactile" in failed.output
    statuses = {s.stage: s for s in workdir_status(tmp_path / "w", releases)}
    assert statuses["tactile"].failed == 1, statuses["tactile"]

    # status while a first run is in its object stage: no object table yet
    (tmp_path / "w" / "objects" / "objects.parquet").unlink()
    statuses = {s.stage: s for s in workdir_status(tmp_path / "w", releases)}
    assert statuses["tactile"].state == "pending"
