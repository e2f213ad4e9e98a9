"""examples/train_stream.py trains Finetune and ER over a release and reports L_i, mAL, F."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from graspdata.resources import pipeline_path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "train_stream.py"


def _example():
    spec = importlib.util.spec_from_file_location("train_stream", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _check(results, k):
    assert [r["strategy"] for r in results] == ["finetune", "er"]
    for result in results:
        assert len(result["average_loss"]) == k
        assert all(math.isfinite(v) and v > 0 for v in result["average_loss"])
        assert result["mal"] == pytest.approx(sum(result["average_loss"]) / k)
        assert result["forgetting"] >= 0
        for i, row in enumerate(result["loss_matrix"]):
            assert all(math.isfinite(v) for v in row[: i + 1])
    assert results[0]["loss_matrix"] != results[1]["loss_matrix"]  # replay changed training


def test_trains_finetune_and_er_and_prints_the_metrics(release_path, capsys):
    results = _example().main([str(release_path), "--experiences", "3", "--steps", "4", "--json"])
    _check(results, 3)
    out = capsys.readouterr().out
    for strategy in ("finetune", "er"):
        assert f"{strategy}:" in out
    assert out.count("L_3 = ") == 2 and out.count("mAL = ") == 2 and out.count("F = ") == 2
    figures = json.loads(out.strip().splitlines()[-1])
    assert figures["er"]["mal"] == pytest.approx(results[1]["mal"])


@pytest.mark.slow
def test_trains_on_the_quickstart_release(tmp_path):
    # CI builds the quickstart release in its main job and names it here, rather than build
    # it twice; otherwise the quickstart's grasp stages only (its Cornell and tactile stages
    # do not touch the grasp release).
    built = os.environ.get("GRASPDATA_QUICKSTART_RELEASE")
    if built:
        _check(_example().main([built, "--experiences", "4", "--steps", "10"]), 4)
        return
    config = tmp_path / "quickstart-grasps.toml"
    text = pipeline_path("quickstart").read_text()
    stages = 'stages = ["objects", "sample", "simulate", "filter", "split", "release"]'
    config.write_text(re.sub(r"^stages = .*$", stages, text, count=1, flags=re.M))
    subprocess.run(
        [sys.executable, "-m", "graspdata.cli.main", "run", str(config), "-w", str(tmp_path / "W")],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    release = tmp_path / "releases" / "quickstart" / "1.0.0"
    _check(_example().main([str(release), "--experiences", "4", "--steps", "10"]), 4)
