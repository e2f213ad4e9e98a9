"""The stream's view of a release: the one reader (:mod:`graspdata.release.reader`) plus torch.

``open_release(path) -> Release`` validates the release as the reader does;
``Experience.dataset(split)`` adds the map-style torch Dataset a CL library wants.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from graspdata.release import reader
from graspdata.release.reader import ReleaseFormatError

if TYPE_CHECKING:
    from graspdata.stream.datasets import ExperienceDataset

__all__ = ["Experience", "Release", "ReleaseFormatError", "open_release"]


class Experience(reader.Experience):
    """An experience of the reader, plus :meth:`dataset` for map-style training."""

    def dataset(self, split: str, only_successful: bool = True) -> ExperienceDataset:
        """A map-style ``torch.utils.data.Dataset`` of this experience's grasps of ``split``."""
        from graspdata.stream.datasets import ExperienceDataset

        return ExperienceDataset(self, split, only_successful)


class Release(reader.Release):
    """The reader's release whose experiences can make torch datasets."""

    experience_class = Experience


def open_release(path: str | Path, verify_hashes: bool = False) -> Release:
    """Open and validate the release folder ``RELEASES/<name>/<version>``.

    ``verify_hashes`` also compares the sha256 of every file the stream reads with the
    manifest (reads them once; about 1 s per GB).
    """
    return Release.open(path, verify_hashes)
