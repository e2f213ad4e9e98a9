"""Incomplete runs: failed tasks publish nothing (exit 1); a release command finishes a run."""

from __future__ import annotations

import os
import shutil
import stat

import pytest
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.config import parse_config
from graspdata.release.plan import PlanError, object_decisions
from tests.pipeline.conftest import with_stages
from tests.pipeline.tiny import tiny_config, tiny_toml

runner = CliRunner()


def _break_a_hull(work):
    """Truncate one object's first collision hull: MuJoCo cannot load that object."""
    hull = sorted((work / "objects").glob("*/hull_000.stl"))[0]
    backup = hull.with_suffix(".good")
    shutil.copyfile(hull, backup)
    hull.write_bytes(hull.read_bytes()[:100])
    return hull, backup


def test_failed_trials_hold_back_the_release_until_a_rerun_completes(
    sampled_copy, tiny_meshes, tmp_path
):
    config = tmp_path / "tiny.toml"  # without the object stage, which would rebuild the hull
    config.write_text(tiny_toml(tiny_meshes).replace('"objects", "sample"', '"sample"'))
    hull, backup = _break_a_hull(sampled_copy)
    broken = hull.parent.name
    args = ["--quiet", "run", str(config), "-w", str(sampled_copy), "-j", "1"]
    args += ["--releases", str(tmp_path / "releases"), "--data-cards", str(tmp_path / "cards")]
    result = runner.invoke(app, args)
    output = " ".join(result.output.split())
    assert result.exit_code == 1, result.output
    assert "incomplete: simulate (1 failed task)" in output
    assert "not run, since they read its output: filter, split, release" in output
    assert not (tmp_path / "releases").exists()  # nothing published without the object
    assert result.output.count("not run") >= 3  # the table's rows of filter, split, release

    shutil.copyfile(backup, hull)  # fixed: the rerun simulates it and publishes all three
    backup.unlink()
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    release = tmp_path / "releases" / "tiny" / "1.0.0"
    assert f'"{broken}"' in (release / "manifest.json").read_text()
    umask = os.umask(0)
    os.umask(umask)
    for published in (release, release / "manifest.json", tmp_path / "cards" / "tiny.md"):
        default = 0o777 if published.is_dir() else 0o666  # readable by whom the umask allows
        assert stat.S_IMODE(published.stat().st_mode) == default & ~umask, published


def test_a_release_refuses_objects_whose_trials_are_missing(finished_run, tiny_meshes, tmp_path):
    work, _, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    missing = sorted((copy / "trials").glob("*.parquet"))[0]
    missing.unlink()  # as a failed or unfinished simulate leaves it
    config = with_stages(parse_config(tiny_config(tiny_meshes)), ["release"])
    with pytest.raises(PlanError, match=f"have candidates but no trials \\({missing.stem}\\)"):
        object_decisions(copy, config)


def test_the_release_command_republishes_the_runs_release_byte_for_byte(finished_run, tmp_path):
    """Finishing an interrupted run with ``graspdata release`` gives the run's bytes."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    again = tmp_path / "releases"
    result = runner.invoke(
        app,
        ["--quiet", "release", "-w", str(copy), "--releases", str(again)]
        + ["--data-cards", str(tmp_path / "cards")],
    )
    assert result.exit_code == 0, result.output
    run_manifest = releases / "tiny" / "1.0.0" / "manifest.json"
    assert (again / "tiny" / "1.0.0" / "manifest.json").read_bytes() == run_manifest.read_bytes()
    result = runner.invoke(  # into the run's own folder: identical, so accepted
        app,
        ["--quiet", "release", "-w", str(copy), "--releases", str(releases)]
        + ["--data-cards", str(tmp_path / "cards")],
    )
    assert result.exit_code == 0 and "already published, identical" in result.output
