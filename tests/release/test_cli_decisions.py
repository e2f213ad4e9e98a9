"""What ``graspdata filter`` and ``split`` report is what ``graspdata release`` publishes.

Each test drives the commands as a user would, then reads the published manifest and
grasp tables, so a release that recomputed the decisions from the config would fail.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pyarrow.parquet as pq
from typer.testing import CliRunner

from graspdata.cli.main import app

runner = CliRunner()


def _invoke(*args: str):
    return runner.invoke(app, ["--quiet", *args], catch_exceptions=False)


def _release(work: Path, out: Path) -> dict:
    args = ["-w", str(work), "--releases", str(out / "releases"), "--data-cards", str(out)]
    result = _invoke("release", *args, "--name", "decided", "--version", "1.0.0")
    assert result.exit_code == 0, result.output
    manifest = out / "releases" / "decided" / "1.0.0" / "manifest.json"
    return json.loads(manifest.read_text())


def _split_counts(output: str) -> tuple[int, int, int]:
    found = re.search(r"train (\d+), val (\d+), test (\d+)", output)
    assert found, output
    return tuple(int(n) for n in found.groups())


def _published_rows(manifest_path: Path) -> int:
    release = manifest_path.parent
    return sum(pq.ParquetFile(p).metadata.num_rows for p in (release / "grasps").glob("*.parquet"))


def test_split_ratios_and_seed_reach_the_release(workdir, tmp_path):
    work = shutil.copytree(workdir, tmp_path / "work")
    split = _invoke("split", "-w", str(work), "--ratios", "8:1:1", "--seed", "3")
    assert split.exit_code == 0, split.output
    reported = _split_counts(split.output)
    manifest = _release(work, tmp_path)
    published = manifest["counts"]["grasps"]
    assert (published["train"], published["val"], published["test"]) == reported
    assert manifest["split"]["ratios"] == {"train": 8.0, "val": 1.0, "test": 1.0}
    assert manifest["split"]["seed"] == 3


def test_included_failures_reach_the_release(workdir, tmp_path):
    work = shutil.copytree(workdir, tmp_path / "work")
    split = _invoke("split", "-w", str(work), "--include-failures")
    assert split.exit_code == 0, split.output
    reported = sum(_split_counts(split.output))
    assert reported == pq.read_metadata(work / "dataset" / "splits.parquet").num_rows
    manifest = _release(work, tmp_path)
    assert manifest["split"]["include_failures"] is True
    assert sum(manifest["counts"]["grasps"].values()) == reported
    assert _published_rows(tmp_path / "releases" / "decided" / "1.0.0" / "manifest.json") == (
        reported
    )


def test_the_filter_decision_reaches_split_and_release(workdir, tmp_path):
    work = shutil.copytree(workdir, tmp_path / "work")
    filtered = _invoke("filter", "-w", str(work), "--min-successes", "12")
    assert filtered.exit_code == 0, filtered.output
    kept, total = (int(n) for n in re.search(r"kept (\d+) of (\d+)", filtered.output).groups())
    assert (kept, total) == (2, 4)
    split = _invoke("split", "-w", str(work))
    assert split.output.startswith(f"{kept} objects:"), split.output
    manifest = _release(work, tmp_path)
    assert manifest["counts"]["objects_kept"] == kept
    assert manifest["filter"]["min_successes"] == 12


def test_a_release_config_that_contradicts_the_decisions_is_refused(workdir, tmp_path):
    work = shutil.copytree(workdir, tmp_path / "work")
    assert _invoke("split", "-w", str(work), "--ratios", "8:1:1").exit_code == 0
    config = tmp_path / "other.toml"
    config.write_text('[pipeline]\nname = "x"\nstages = ["release"]\n[release]\n')
    args = ["-w", str(work), "-c", str(config), "--releases", str(tmp_path / "releases")]
    refused = _invoke("release", *args)
    assert refused.exit_code == 2
    assert "graspdata split decided this dataset with" in refused.output
    assert "ratios 8:1:1" in refused.output and "ratios 6:2:2" in refused.output
    assert not (tmp_path / "releases").exists()
