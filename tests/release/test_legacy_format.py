"""A format 2.0.0 grasp release, written by the version before kinds were named, still reads."""

from __future__ import annotations

import json
from pathlib import Path

from graspdata.checks import check_release
from graspdata.release.diff import diff_releases
from graspdata.release.interop import export_hdf5
from graspdata.release.reader import open_release
from graspdata.stream import ExperienceStream

LEGACY = Path(__file__).parents[1] / "data" / "release-format-2.0.0"


def test_the_legacy_manifest_has_no_kind():
    manifest = json.loads((LEGACY / "manifest.json").read_text())
    assert manifest["format_version"] == "2.0.0" and "kind" not in manifest


def test_the_reader_opens_it_as_a_grasp_release():
    release = open_release(LEGACY, verify_hashes=True)
    assert (release.manifest.kind, release.manifest.format_version) == ("grasps", "2.0.0")
    assert [e.object_id for e in release.experiences()] == release.manifest.experience_order
    assert release.joint_names == tuple(release.manifest.hand.joint_names)


def test_it_streams_every_training_grasp_once():
    release = open_release(LEGACY)
    stream = ExperienceStream(release, "train", seed=0, batch_size=4)
    seen = [g for batch in stream for g in batch["grasp_id"]]
    assert len(seen) == len(set(seen)) == release.manifest.counts.grasps.train


def test_every_check_passes():
    report = check_release(LEGACY)
    assert report.ok, "\n".join(report.lines())
    assert report.skipped == {}


def test_diff_and_export_read_it(tmp_path):
    assert diff_releases(LEGACY, LEGACY).identical
    files = export_hdf5(LEGACY, tmp_path / "h5")
    assert [f.stem for f in files] == open_release(LEGACY).manifest.experience_order
