"""TEST HELPERS: the objects + Cornell pipeline on a flat box and a can (real stages)."""

from __future__ import annotations

from pathlib import Path

import trimesh

from graspdata.config import (
    CornellStageConfig,
    ObjectSetConfig,
    ObjectsStageConfig,
    PipelineConfig,
    PipelineSection,
    ProcessingConfig,
)
from graspdata.pipeline import run_pipeline
from graspdata.runs.summary import PipelineSummary
from tests.conftest import write_mesh

BOX_EXTENTS_M = (0.045, 0.12, 0.02)  # the 120 mm side never fits the gripper
SEED = 3
IMAGES = 10  # Width-10 needs ten


def fast_processing() -> ProcessingConfig:
    """The settings of tests/conftest.py's ``fast_processing`` (a function-scoped fixture)."""
    return ProcessingConfig.model_validate(
        {
            "point_count": 256,
            "coacd": {"preprocess_resolution": 30, "mcts_iterations": 40, "max_convex_hull": 8},
        }
    )


def cornell_pipeline(mesh_root: Path, images: int = IMAGES, seed: int = SEED) -> PipelineConfig:
    return PipelineConfig(
        pipeline=PipelineSection(name="cornell-test", seed=seed, stages=["objects", "cornell"]),
        objects=ObjectsStageConfig(
            sets=[ObjectSetConfig(source="mesh-dir", path=mesh_root)],
            processing=fast_processing(),
        ),
        cornell=CornellStageConfig(images=images),
    )


def write_meshes(root: Path) -> Path:
    write_mesh(root / "box" / "flat.stl", trimesh.creation.box(BOX_EXTENTS_M))
    write_mesh(root / "can" / "short.stl", trimesh.creation.cylinder(0.03, 0.08, sections=32))
    return root


def run_cornell_pipeline(meshes: Path, work: Path) -> PipelineSummary:
    """The pipeline, publishing into ``work/releases`` (and no data card copy)."""
    return run_pipeline(
        cornell_pipeline(meshes),
        work,
        executor_kind="inline",
        show_progress=False,
        releases_dir=work / "releases",
        data_cards_dir=None,
    )
