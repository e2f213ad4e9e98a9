"""Shared fixtures: small meshes and folder layouts the tests write themselves."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import trimesh

from graspdata.config import ProcessingConfig


def pytest_configure(config: pytest.Config) -> None:
    """Turn Ray's token authentication off before any test module imports ray.

    Ray 2.61 reads ``RAY_AUTH_MODE`` when it is imported, not when a cluster starts: a
    value set later reaches the started cluster but not the client, which then fails
    with ``AuthenticationError``. The tests start their own local instances, so they
    need no token, and without one Ray writes nothing into the home folder.
    """
    os.environ["RAY_AUTH_MODE"] = "disabled"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """One xdist group per test folder (``--dist loadgroup`` in pyproject.toml).

    A folder's session fixtures (a release, a workdir, a tactile set) then get built by
    one test process, not by every process that draws one of its modules.
    """
    root = Path(__file__).parent
    for item in items:
        path = Path(item.path)
        if not path.is_relative_to(root):
            continue  # a test file named from elsewhere: xdist groups it by itself
        relative = path.relative_to(root)
        folder = relative.parts[0] if len(relative.parts) > 1 else relative.stem
        item.add_marker(pytest.mark.xdist_group(folder))


@pytest.fixture
def fast_processing() -> ProcessingConfig:
    """Processing settings that keep coacd and sampling quick in tests."""
    return ProcessingConfig.model_validate(
        {
            "point_count": 256,
            "coacd": {"preprocess_resolution": 30, "mcts_iterations": 40, "max_convex_hull": 8},
        }
    )


def write_mesh(path: Path, mesh: trimesh.Trimesh) -> Path:
    """Export ``mesh`` to ``path`` (format from the suffix), creating folders."""
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return path


def can_mesh(radius: float = 0.033, height: float = 0.1) -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=radius, height=height, sections=32)


def box_mesh(extents: tuple[float, float, float] = (0.05, 0.07, 0.09)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents)
