"""Fixtures: a real tiny pipeline run (objects, sampler, MuJoCo trials, release) to judge."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import pytest

from graspdata.config import parse_config
from graspdata.pipeline import run_pipeline
from graspdata.release.reader import open_release
from tests.pipeline.tiny import tiny_config, write_meshes

SUCCESS_COLUMNS = ["object_id", "wrist_translation", "wrist_quaternion_wxyz", "joint_angles"]


@pytest.fixture(scope="session")
def judged_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(workdir, release) of the tiny pipeline with 40 candidates per object."""
    root = tmp_path_factory.mktemp("judged")
    meshes = write_meshes(root / "meshes")
    summary = run_pipeline(
        parse_config(tiny_config(meshes, candidates=40)),
        root / "work",
        workers=2,
        show_progress=False,
        releases_dir=root / "releases",
        data_cards_dir=None,
    )
    return root / "work", summary.release.path


@pytest.fixture(scope="session")
def release(judged_run) -> Path:
    return judged_run[1]


@pytest.fixture(scope="session")
def successes(release: Path) -> pa.Table:
    """Every released success as a prediction: its settled pose and θ, and its grasp id."""
    opened = open_release(release)
    parts = [e.read_grasps([*SUCCESS_COLUMNS, "grasp_id"]) for e in opened.experiences()]
    return pa.concat_tables(parts)
