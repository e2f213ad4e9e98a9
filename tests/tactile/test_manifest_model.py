"""The visual-tactile manifest model: a published manifest parses; a broken one names its faults."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from graspdata.tactile import layout
from graspdata.tactile.manifest_model import TactileManifest, parse_tactile_manifest
from graspdata.tactile.stream import TactileReleaseError, read_tactile_manifest


def _manifest(release: Path) -> dict:
    return json.loads((release / layout.MANIFEST).read_text())


def test_a_published_manifest_parses_into_typed_fields(tactile_release):
    data = _manifest(tactile_release)
    manifest, problems = parse_tactile_manifest(data)
    assert problems == []
    assert isinstance(manifest, TactileManifest)
    assert manifest.kind == "visual-tactile"
    assert manifest.format_version == layout.FORMAT_VERSION
    assert [phase.name for phase in manifest.protocol.phases][:2] == ["approach", "close"]
    assert len(manifest.sensors.taxels.names) == len(manifest.sensors.taxels.pos_m)
    assert manifest.counts.trials == manifest.counts.success + manifest.counts.failure


def test_a_broken_manifest_names_each_fault(tactile_release):
    data = copy.deepcopy(_manifest(tactile_release))
    data["objects"][0] = "../escape"
    data["conditions"]["directions"] = ["sideways"]
    del data["counts"]["success"]
    manifest, problems = parse_tactile_manifest(data)
    assert manifest is None
    text = "\n".join(problems)
    assert "objects" in text and "directions" in text and "success" in text, text


def test_the_reader_refuses_a_manifest_that_breaks_the_model(tactile_release, tmp_path):
    assert read_tactile_manifest(tactile_release).layout.trials == layout.TRIALS_TABLE
    broken = tmp_path / "release"
    broken.mkdir()
    data = copy.deepcopy(_manifest(tactile_release))
    data["sensors"]["sample_rate_hz"] = "fast"
    (broken / layout.MANIFEST).write_text(json.dumps(data))
    with pytest.raises(TactileReleaseError, match="sample_rate_hz"):
        read_tactile_manifest(broken)
