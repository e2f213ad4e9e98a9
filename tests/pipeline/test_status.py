"""``graspdata status`` says what is true after the single-stage commands change a workdir."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.runs.status import workdir_status
from graspdata.stage import StageStatus


def _invoke(*args: str):
    result = CliRunner().invoke(app, ["--quiet", *args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


def _states(work: Path, releases: Path) -> dict[str, StageStatus]:
    return {s.stage: s for s in workdir_status(work, releases)}


def test_a_new_split_rule_leaves_the_filter_table_current(finished_run, tmp_path):
    """The filter table carries each kept object's split sizes: ``split --ratios`` rewrites
    them, so filter is not left stale, and the rule still reaches the release."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    _invoke("split", "-w", str(copy), "--ratios", "8:1:1")
    states = _states(copy, releases)
    assert states["filter"].state == "done", states["filter"]
    assert states["split"].state == "done", states["split"]
    decided = pq.read_table(copy / "dataset" / "objects.parquet").to_pylist()
    assigned = pq.read_table(copy / "dataset" / "splits.parquet").to_pylist()
    for row in (r for r in decided if r["kept"]):
        mine = [a["split"] for a in assigned if a["object_id"] == row["object_id"]]
        sizes = (mine.count("train"), mine.count("val"), mine.count("test"))
        assert (row["n_train"], row["n_val"], row["n_test"]) == sizes
    out = tmp_path / "out"
    args = ["-w", str(copy), "--releases", str(out), "--data-cards", str(tmp_path / "cards")]
    _invoke("release", *args, "--version", "2.0.0")
    manifest = json.loads((out / "tiny" / "2.0.0" / "manifest.json").read_text())
    assert manifest["split"]["ratios"] == {"train": 8.0, "val": 1.0, "test": 1.0}


def test_a_missing_object_folder_or_file_is_not_done(finished_run, tmp_path):
    """The object table is not the truth of the folders: one deleted (or a file of one) is
    built again by the next run, so status counts it pending; no file is hashed for it."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    shutil.rmtree(copy / "objects" / "mesh_box")
    objects = _states(copy, releases)["objects"]
    assert (objects.state, objects.done, objects.pending) == ("partial", 2, 1), objects
    assert "mesh_box" in objects.detail
    (copy / "objects" / "mesh_can" / "cloud.npz").unlink()
    objects = _states(copy, releases)["objects"]
    assert (objects.state, objects.done, objects.pending) == ("partial", 1, 2), objects
    assert "mesh_can" in objects.detail


def test_a_held_back_stage_counts_nothing_done(finished_run, tmp_path):
    """A stage that waits for its inputs, or that its last run stopped in, is pending, and
    its counts say so: its done items count as pending (``status --json``)."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    shutil.rmtree(copy / "objects" / "mesh_box")  # the next run builds it again
    args = ["status", str(copy), "--releases", str(releases), "--json"]
    stages = {s["stage"]: s for s in json.loads(_invoke(*args).output)["stages"]}
    assert stages["objects"]["state"] == "partial"
    for name in ("sample", "simulate", "filter", "split", "release"):
        stage = stages[name]
        assert stage["state"] == "pending", stage
        assert stage["detail"].startswith("waits for objects (partial)"), stage
        assert stage["done"] == 0 and stage["pending"] >= 1, stage
    assert stages["sample"]["pending"] == 3  # its three sampled objects
    assert "published " in stages["release"]["detail"]  # what the files hold stays told

    copy = shutil.copytree(work, tmp_path / "stopped")
    log = sorted((copy / "logs").glob("run-*.jsonl"))[-1]
    events = [json.loads(line) for line in log.read_text().splitlines()]
    kept = [e for e in events if e["event"] != "run_end"]
    kept = [e for e in kept if not (e["event"] == "stage_end" and e["stage"] == "release")]
    log.write_text("".join(json.dumps(e) + "\n" for e in kept))  # stopped in the release
    release = _states(copy, releases)["release"]
    assert (release.state, release.done, release.pending) == ("pending", 0, 1), release
    assert release.detail.startswith("its last run stopped in it")


def test_the_release_is_done_only_as_built_from_the_present_workdir(finished_run, tmp_path):
    """Done: the configured version exists and is what this workdir published from its
    present inputs. A new split makes it stale; a ``--force`` version published after is
    named, and is done once it is the configured one."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    moved = shutil.copytree(releases, tmp_path / "releases")  # a release is known by content
    assert _states(copy, moved)["release"].state == "done"
    _invoke("split", "-w", str(copy), "--ratios", "8:1:1")
    release = _states(copy, moved)["release"]
    assert (release.state, release.done, release.stale) == ("stale", 0, 1), release
    assert "earlier state of this workdir" in release.detail
    args = ["-w", str(copy), "--releases", str(moved), "--data-cards", str(tmp_path / "cards")]
    _invoke("release", *args, "--force", "1.0.1")
    release = _states(copy, moved)["release"]
    assert release.state == "stale", release
    assert "last published tiny 1.0.1" in release.detail
    assert release.detail.endswith("from the present state")
    resolved = json.loads((copy / "pipeline.resolved.json").read_text())
    resolved["release"]["version"] = "1.0.1"
    (copy / "pipeline.resolved.json").write_text(json.dumps(resolved))
    release = _states(copy, moved)["release"]
    assert (release.state, release.done) == ("done", 1), release
    manifest = moved / "tiny" / "1.0.1" / "manifest.json"  # replaced by another workdir's
    manifest.write_text(manifest.read_text().replace('"tiny"', '"tiny" '))
    release = _states(copy, moved)["release"]
    assert release.state == "stale" and "not the release this workdir published" in release.detail


def test_a_truncated_trial_file_is_stale_not_a_crash(finished_run, tmp_path):
    """Status reads each trial file's key; a truncated one is named by its bytes, so the
    tables built from it are stale and the rerun says what is wrong with the file."""
    work, releases, _ = finished_run
    copy = shutil.copytree(work, tmp_path / "work")
    trial = sorted((copy / "trials").glob("*.parquet"))[0]
    trial.write_bytes(trial.read_bytes()[:100])
    states = _states(copy, releases)
    assert states["filter"].state != "done", states["filter"]
    assert states["release"].state != "done", states["release"]
