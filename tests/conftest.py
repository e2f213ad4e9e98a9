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


def _has_xdist(config: pytest.Config) -> bool:
    return config.pluginmanager.hasplugin("xdist")


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """``-n auto --dist loadgroup`` unless the command line says otherwise, where
    pytest-xdist is installed; without it the tests run in one process.

    In ``addopts`` the two options made pytest refuse to start without pytest-xdist
    ("unrecognized arguments: -n"). This runs before xdist's own hook reads them. A
    worker (it has ``workerinput``) starts no workers of its own; it sends the groups
    when the controller distributes by group (``pytest_configure_node``).
    """
    if not _has_xdist(config):
        return
    option = config.option
    if hasattr(config, "workerinput"):
        option.loadgroup = config.workerinput.get("graspdata_dist") == "loadgroup"
        return
    if option.numprocesses is None and not option.tx:
        option.numprocesses = "auto"
    if option.dist == "no" and not option.distload:
        option.dist = "loadgroup"  # xdist turns it off again for -n 0 (and --pdb)


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node: object) -> None:
    """Tell each xdist worker the controller's ``--dist``: the worker's own options do
    not hold the default ``pytest_cmdline_main`` chose, and only with ``loadgroup``
    does it send the test folders' groups."""
    node.workerinput["graspdata_dist"] = node.config.option.dist  # type: ignore[attr-defined]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """One xdist group per test folder (``--dist loadgroup``, ``pytest_cmdline_main``).

    A folder's session fixtures (a release, a workdir, a tactile set) then get built by
    one test process, not by every process that draws one of its modules.
    """
    if not _has_xdist(config):
        return  # the mark is xdist's: unknown (a warning per test) without it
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
