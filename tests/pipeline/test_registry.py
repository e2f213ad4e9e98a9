"""The stage registry: one line per stage, from which the config, the runner, the
single-stage commands, ``graspdata status`` and the summary are derived."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import get_args

from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.config import StageName
from graspdata.runs.lock import workdir_lock
from graspdata.runs.log import read_events, run_logs
from graspdata.stage import Stage, get_stage
from graspdata.stages import REGISTRY, STAGE_NAMES

runner = CliRunner()


def test_every_registry_line_loads_its_stage():
    for entry in REGISTRY:
        stage = get_stage(entry.name)
        assert isinstance(stage, Stage) and stage.name == entry.name
    assert get_args(StageName) == STAGE_NAMES  # the config's stage names come from here


def test_an_unknown_stage_is_named():
    try:
        get_stage("evaluate-later")
    except KeyError as error:
        assert "unknown stage 'evaluate-later'" in str(error)
    else:
        raise AssertionError("get_stage accepted an unknown stage")


def test_a_single_stage_command_takes_the_lock_and_writes_a_run_log(finished_run, tmp_path):
    work = shutil.copytree(finished_run[0], tmp_path / "work")
    resolved = (work / "pipeline.resolved.json").read_bytes()
    with workdir_lock(work):
        busy = runner.invoke(app, ["--quiet", "filter", "-w", str(work), "--min-successes", "2"])
    assert busy.exit_code == 1 and "in use by a running graspdata" in busy.output
    done = runner.invoke(app, ["--quiet", "filter", "-w", str(work), "--min-successes", "2"])
    assert done.exit_code == 0, done.output
    events = read_events(run_logs(work)[-1])
    assert [e["stage"] for e in events if e["event"] == "stage_end"] == ["filter"]
    assert events[0]["stages"] == ["filter"] and events[-1]["event"] == "run_end"
    assert (work / "pipeline.resolved.json").read_bytes() == resolved  # still the run's config
    status = json.loads(runner.invoke(app, ["status", str(work), "--json"]).output)
    assert status["stages"][0]["state"] == "done"  # a later filter run interrupts no objects


def test_a_config_can_list_a_new_stage_that_takes_no_settings(finished_run, tmp_path):
    """As a user adds one: a registry line read when graspdata is imported, and a config
    that lists the stage with no section of its own (a fresh interpreter, as `graspdata`)."""
    work = shutil.copytree(finished_run[0], tmp_path / "work")
    script = f"""
import graspdata.stages as stages
line = stages.StageEntry("inventory", ("objects",), "tests.pipeline.example_stage")
stages.REGISTRY = (*stages.REGISTRY, line)
stages.STAGE_NAMES = tuple(entry.name for entry in stages.REGISTRY)
stages.STAGE_READS = {{entry.name: entry.reads for entry in stages.REGISTRY}}
from graspdata.config import parse_config
from graspdata.pipeline import run_pipeline
config = parse_config({{"pipeline": {{"name": "count", "stages": ["inventory"]}}}})
print("counted", run_pipeline(config, {str(work)!r}, workers=1, show_progress=False).inventory)
"""
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=Path.cwd(), check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "counted 3" in done.stdout


def test_a_new_stage_is_one_module_and_one_registry_line(finished_run, tmp_path, monkeypatch):
    from graspdata import stages
    from graspdata.config import parse_config
    from graspdata.pipeline import run_pipeline

    line = stages.StageEntry("inventory", ("objects",), "tests.pipeline.example_stage")
    monkeypatch.setattr(stages, "REGISTRY", (*stages.REGISTRY, line))
    work = shutil.copytree(finished_run[0], tmp_path / "work")
    config = parse_config({"pipeline": {"name": "count", "stages": ["filter"]}, "filter": {}})
    summary = run_pipeline(config, work, show_progress=False, stages=["inventory"])
    assert summary.inventory == 3
    end = [e for e in read_events(run_logs(work)[-1]) if e["event"] == "stage_end"]
    assert end[0]["stage"] == "inventory" and end[0]["done"] == "3 objects"
