"""The run log, the end-of-run summary and ``graspdata status`` of the tiny pipeline."""

from __future__ import annotations

import json
import shutil

from rich.console import Console
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.runs.log import read_events, run_logs
from graspdata.runs.status import workdir_status
from graspdata.runs.summary import summary_tables
from graspdata.workdir import trials_dir


def test_every_event_is_one_json_object_with_the_stage_outcomes(finished_run):
    work, _, summary = finished_run
    (log,) = run_logs(work)
    assert log.name == "run-1.jsonl"
    events = read_events(log)
    assert len(events) == len(log.read_text().splitlines())
    kinds = [e["event"] for e in events]
    assert kinds[0] == "run_start" and kinds[-1] == "run_end"
    stages = ["objects", "sample", "simulate", "filter", "split", "release"]
    assert [e["stage"] for e in events if e["event"] == "stage_start"] == stages
    tasks = [e for e in events if e["event"] == "task"]
    assert {e["object_id"] for e in tasks if e["stage"] == "objects"} == {
        "mesh_box",
        "mesh_can",
        "mesh_thin_can",
    }
    assert all(t["status"] == "ok" for t in tasks if t["stage"] == "objects")
    chunks = [t for t in tasks if t["stage"] == "simulate"]
    assert sum(t["n_trials"] for t in chunks) == 36 and all("candidates" in t for t in chunks)
    end = {e["stage"]: e for e in events if e["event"] == "stage_end"}
    assert end["simulate"]["n_success"] == summary.simulate.n_success
    assert end["release"]["content_sha256"] == summary.release.content_sha256


def test_the_summary_shows_time_success_rate_and_rejections(finished_run):
    _, _, summary = finished_run
    console = Console(width=200, record=True)
    for table in summary_tables(summary):
        console.print(table)
    text = console.export_text()
    rate = 100 * summary.simulate.n_success / summary.simulate.n_trials
    assert f"({rate:.1f} %)" in text and "trials/s" in text
    assert "published: " in text and "total" in text
    assert "rejected objects" not in text  # none were rejected


def test_a_held_back_stage_stands_in_its_place_in_the_summary(finished_run):
    import copy

    summary = copy.copy(finished_run[2])
    summary.stage_seconds = {k: v for k, v in summary.stage_seconds.items() if k != "filter"}
    summary.skipped = {"filter": "simulate"}
    console = Console(width=200, record=True)
    console.print(summary_tables(summary)[0])
    rows = [
        line.split("│")[1].strip() for line in console.export_text().splitlines() if "│" in line
    ]
    stages = [name for name in rows if name and name != "stage"]
    assert stages == ["objects", "sample", "simulate", "filter", "split", "release", "total"]


def test_status_tells_done_partial_and_stale(finished_run, tmp_path):
    work, releases, summary = finished_run
    assert [(s.stage, s.state) for s in workdir_status(work, releases)] == [
        ("objects", "done"),
        ("sample", "done"),
        ("simulate", "done"),
        ("filter", "done"),
        ("split", "done"),
        ("release", "done"),
    ]
    copy = shutil.copytree(work, tmp_path / "work")
    (trials_dir(copy) / "mesh_box.parquet").unlink()
    statuses = {s.stage: s for s in workdir_status(copy, releases)}
    assert statuses["simulate"].state == "partial"
    assert (statuses["simulate"].done, statuses["simulate"].pending) == (2, 1)
    assert statuses["simulate"].detail == "trials 24/36"
    assert statuses["filter"].state == "stale" and statuses["split"].state == "stale"
    result = CliRunner().invoke(app, ["status", str(copy), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["last_run"]["finished"] is True
    assert [s["state"] for s in data["stages"]][:3] == ["done", "done", "partial"]
    release = data["stages"][5]  # published, but not what the workdir would publish now
    assert release["state"] == "stale" and "earlier state of this workdir" in release["detail"]

    (copy / "objects" / "objects.parquet").unlink()  # as a run stopped in the object stage
    states = {s.stage: (s.state, s.detail) for s in workdir_status(copy, releases)}
    assert states["objects"] == (
        "partial",
        "3 of 3 configured objects built; the table lists them once the stage ends",
    )
    assert states["sample"][0] == "pending"
    assert states["sample"][1].startswith("waits for objects (partial)")


def test_the_release_manifest_holds_the_resolved_config(finished_run):
    work, _, summary = finished_run
    manifest = json.loads((summary.release.path / "manifest.json").read_text())
    resolved = json.loads((work / "pipeline.resolved.json").read_text())
    used = ("objects", "sample", "simulate", "filter", "split", "release")
    stages = [s for s in resolved["pipeline"]["stages"] if s in used]
    assert manifest["pipeline_config"] == {
        "pipeline": {**resolved["pipeline"], "stages": stages},
        **{name: resolved[name] for name in used},
    }


def test_bad_executor_options_are_one_line_usage_errors(tmp_path):
    runner = CliRunner()
    bad = runner.invoke(app, ["run", "quickstart", "-w", str(tmp_path), "--executor", "dask"])
    assert (
        bad.exit_code == 2 and "--executor 'dask': choose one of local, inline, ray" in bad.output
    )
    stray = runner.invoke(app, ["run", "quickstart", "-w", str(tmp_path), "--address", "auto"])
    assert stray.exit_code == 2 and "--address applies to --executor ray only" in stray.output
    assert not (tmp_path / "logs").exists()  # refused before any work


def test_status_reads_releases_and_failures_past_a_later_single_stage_command(
    finished_run, tmp_path
):
    """A cache-hit `graspdata sample` logs the default ./releases; the release is where the
    run published it, and an older log's failures of a stage not run again still count."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    assert {s.stage: s.state for s in workdir_status(copy)}["release"] == "done"
    logs = run_logs(copy)
    events = read_events(logs[-1])
    (lost,) = sorted(trials_dir(copy).glob("*.parquet"))[:1]
    failure = {"event": "task", "stage": "simulate", "ok": False, "object_id": lost.stem}
    logs[-1].write_text("".join(json.dumps(e) + "\n" for e in [events[0], failure, *events[1:]]))
    candidates = json.loads((copy / "pipeline.resolved.json").read_text())["sample"]
    args = ["--quiet", "sample", "-w", str(copy), "-j", "1"]
    args += ["-n", str(candidates["candidates_per_object"])]  # the run's: all cache hits
    sample = CliRunner().invoke(app, args)
    assert sample.exit_code == 0, sample.output
    assert len(run_logs(copy)) == len(logs) + 1
    states = {s.stage: s for s in workdir_status(copy)}
    assert states["release"].state == "done", states["release"]
    lost.unlink()  # as if its simulation had failed in the run
    states = {s.stage: s for s in workdir_status(copy)}
    assert states["simulate"].failed == 1, states["simulate"]


def test_an_audited_release_is_republished_identical_after_a_plain_simulate(tiny_meshes, tmp_path):
    """The audit is published when the config asks for it and it audited these trials; a
    later cache-hit `graspdata simulate` (no --audit) must not change what is published,
    and a config without an audit publishes none."""
    from graspdata.config import parse_config
    from graspdata.pipeline import run_pipeline
    from tests.pipeline.tiny import tiny_config

    data = tiny_config(tiny_meshes)
    data["simulate"]["audit_trials"] = 3
    work, releases = tmp_path / "work", tmp_path / "releases"

    def run(config_data, into):
        return run_pipeline(
            parse_config(config_data),
            work,
            workers=1,
            show_progress=False,
            releases_dir=into,
            data_cards_dir=None,
        )

    first = run(data, releases)
    manifest = json.loads((first.release.path / "manifest.json").read_text())
    assert manifest["simulation"]["label_audit"]["n_trials"] == 3
    simulate = CliRunner().invoke(app, ["--quiet", "simulate", "-w", str(work), "-j", "1"])
    assert simulate.exit_code == 0, simulate.output
    again = run(data, releases)
    assert again.release.already_published  # identical content
    data["simulate"]["audit_trials"] = 0
    unaudited = run(data, tmp_path / "other")
    manifest = json.loads((unaudited.release.path / "manifest.json").read_text())
    assert "label_audit" not in manifest["simulation"]


def test_status_follows_the_configured_release_and_a_run_that_stopped(finished_run, tmp_path):
    """A new version whose run stopped before publishing is not done because 1.0.0 is; a
    refused publish (the version exists with other content) is not done either."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    resolved = json.loads((copy / "pipeline.resolved.json").read_text())
    resolved["release"]["version"] = "2.0.0"
    (copy / "pipeline.resolved.json").write_text(json.dumps(resolved))
    states = {s.stage: s for s in workdir_status(copy)}
    assert states["release"].state == "pending"
    assert "2.0.0 not published; last published tiny 1.0.0" in states["release"].detail
    resolved["release"]["version"] = "1.0.0"
    (copy / "pipeline.resolved.json").write_text(json.dumps(resolved))
    assert {s.stage: s.state for s in workdir_status(copy)}["release"] == "done"
    elsewhere = {s.stage: s for s in workdir_status(copy, tmp_path / "elsewhere")}
    assert elsewhere["release"].state == "pending"  # the folder asked for, not the logged one
    assert str(tmp_path / "elsewhere") in elsewhere["release"].detail
    log = run_logs(copy)[-1]  # as a run whose publish was refused: release started, no end
    events = [e for e in read_events(log) if e["event"] not in ("stage_end", "run_end")]
    events += [e for e in read_events(log) if e["event"] == "stage_end" and e["stage"] != "release"]
    events.append({"event": "error", "stage": "release", "error": "already published"})
    log.write_text("".join(json.dumps(e) + "\n" for e in events))
    states = {s.stage: s for s in workdir_status(copy)}
    assert states["release"].state == "pending"
    assert "its last run stopped in it" in states["release"].detail


def test_a_refused_publish_still_shows_what_the_stages_before_it_did(tiny_meshes, tmp_path):
    from tests.pipeline.tiny import tiny_toml

    config = tmp_path / "tiny.toml"
    config.write_text(tiny_toml(tiny_meshes))
    args = ["run", str(config), "-w", str(tmp_path / "w"), "-j", "1"]
    args += ["--releases", str(tmp_path / "r"), "--data-cards", str(tmp_path / "cards")]
    assert CliRunner().invoke(app, ["--quiet", *args]).exit_code == 0
    config.write_text(tiny_toml(tiny_meshes).replace("min_successes = 1", "min_successes = 2"))
    refused = CliRunner().invoke(app, ["--quiet", *args])
    assert refused.exit_code == 1
    assert "already published with different content" in refused.output
    assert "graspdata run" in refused.output and "split" in refused.output  # the table
