"""Fixtures: the hand-made Cornell tree of ``tree.py`` written into a temporary folder."""

from __future__ import annotations

import pytest

from tests.cornell.pipeline import run_cornell_pipeline, write_meshes
from tests.cornell.tree import write_tree


@pytest.fixture
def cornell_root(tmp_path):
    """Nested layout (folders 01 and 02) with z.txt."""
    return write_tree(tmp_path / "cornell")


@pytest.fixture
def unlabelled_root(tmp_path):
    """The same images without z.txt."""
    return write_tree(tmp_path / "cornell-no-z", with_labels=False)


@pytest.fixture(scope="session")
def meshes(tmp_path_factory):
    """A flat box and a can, as mesh files of two families."""
    return write_meshes(tmp_path_factory.mktemp("meshes"))


@pytest.fixture(scope="session")
def workdir(tmp_path_factory, meshes):
    """The objects + Cornell pipeline run once (releases in ``workdir/releases``)."""
    work = tmp_path_factory.mktemp("work")
    summary = run_cornell_pipeline(meshes, work)
    assert summary.cornell is not None and not summary.cornell.synthesis.reused
    return work
