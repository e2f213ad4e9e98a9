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
    (copy / "trials" / "mesh_box.parquet").unlink()
    (copy / "candidates" / "mesh_box.parquet").unlink()  # simulate skips it: filter reads on
    args = ["status", str(copy), "--releases", str(releases), "--json"]
    stages = {s["stage"]: s for s in json.loads(_invoke(*args).output)["stages"]}
    assert stages["sample"]["state"] == "partial"
    for name in ("simulate", "release"):  # filter and split are stale on their own
        stage = stages[name]
        assert stage["state"] == "pending" and "waits for" in stage["detail"], stage
        assert stage["done"] == 0 and stage["pending"] >= 1, stage
    assert stages["simulate"]["pending"] == 2  # its two simulated objects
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
