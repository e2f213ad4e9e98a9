"""Reading experiences in one process and turning gathered rows into batches.

``ExperienceReader`` holds a process's open part files and the clouds array (opened
on first use, so a stream pickles without file handles) and reads clouds in windows
of consecutive experiences: one Zarr call per window instead of one per object.

``make_batch`` builds, as numpy arrays, the batch layout shared by every path of the
package (batched stream, per-sample stream, ``collate_grasps``); ``batch_to_torch``
makes the numeric arrays tensors without copying:

- ``points`` ``(M, N, 3)`` float32: with ``clouds="per_batch"`` the clouds of the M
  experiences present in the batch, each once; with ``"per_sample"`` one per sample;
- ``cloud_index`` ``(B,)`` int64: row of ``points`` of each sample;
- ``wrist_translation`` ``(B, 3)`` (m), ``wrist_quaternion_wxyz`` ``(B, 4)``,
  ``joint_angles`` ``(B, J)`` (rad): float32; ``success`` ``(B,)`` bool;
  ``experience`` ``(B,)`` int64 (0-based stream index);
- ``grasp_id``, ``object_id``: numpy string arrays ``(B,)``.

Every array is gathered with index operations; nothing loops over samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
import zarr

from graspdata.release import layout
from graspdata.release.clouds import CLOUD_CHUNK_OBJECTS
from graspdata.release.nulls import NullItemError
from graspdata.release.reader import Experience, Release, ReleaseFormatError, unreadable_chunk
from graspdata.stream.columns import GraspArrays, read_split_row_groups
from graspdata.transforms import Augmentation

CloudMode = Literal["per_batch", "per_sample"]
CLOUD_MODES = ("per_batch", "per_sample")

# Consecutive experiences whose clouds are read in one call (24 kB each at 2048 points):
# one chunk of clouds.zarr.
CLOUD_WINDOW = CLOUD_CHUNK_OBJECTS


@dataclass(frozen=True)
class LoadedExperience:
    """One experience's selected samples and its cloud, in memory."""

    experience: Experience
    arrays: GraspArrays
    points: np.ndarray  # (N, 3) float32


class ExperienceReader:
    """Reads experiences of one release for one process (no shared handles)."""

    def __init__(self, release: Release, split: str, only_successful: bool) -> None:
        self.release = release
        self.split = split
        self.only_successful = only_successful
        self._parts: dict[str, pq.ParquetFile] = {}
        self._points: Any = None
        self._window: tuple[int, np.ndarray] = (-1, np.empty((0, 0, 3), np.float32))

    def _part(self, relpath: str) -> pq.ParquetFile:
        if relpath not in self._parts:
            self._parts[relpath] = self.release.parquet_file(relpath)
        return self._parts[relpath]

    def cloud(self, index: int) -> np.ndarray:
        """Points ``(N, 3)`` of experience ``index`` (read with its window)."""
        start, window = self._window
        if not start <= index < start + len(window):
            if self._points is None:
                root = zarr.open_group(self.release.root / layout.CLOUDS, mode="r")
                self._points = root[layout.CLOUD_POINTS]
            start = index - index % CLOUD_WINDOW
            try:
                window = np.asarray(self._points[start : start + CLOUD_WINDOW])
            except (OSError, RuntimeError, ValueError) as error:
                where = self.release.root / layout.CLOUDS
                object_id = self.release.experiences()[index].object_id
                raise ReleaseFormatError(unreadable_chunk(where, object_id, error)) from None
            self._window = (start, window)
        return window[index - start]

    def load(self, experience: Experience) -> LoadedExperience:
        """Read the experience's samples; their count must equal ``objects.parquet``'s."""
        return self.load_many([experience])[0]

    def load_many(self, experiences: Sequence[Experience]) -> list[LoadedExperience]:
        """``load`` of several experiences; those of one part file share one Parquet call."""
        by_file: dict[str, list[int]] = {}
        for position, experience in enumerate(experiences):
            by_file.setdefault(experience.grasps_file, []).append(position)
        arrays: dict[int, GraspArrays] = {}
        for relpath, positions in by_file.items():
            groups = [experiences[p].row_groups[self.split] for p in positions]
            try:
                read = read_split_row_groups(
                    self._part(relpath),
                    groups,
                    self.split,
                    self.only_successful,
                    len(self.release.joint_names),
                )
            except NullItemError as error:
                raise ReleaseFormatError(f"{self.release.root / relpath}: {error}") from None
            except (OSError, pa.ArrowException) as error:
                object_ids = ", ".join(experiences[p].object_id for p in positions)
                where = self.release.root / relpath
                raise ReleaseFormatError(unreadable_chunk(where, object_ids, error)) from None
            arrays.update(zip(positions, read, strict=True))
        loaded = []
        for position, experience in enumerate(experiences):
            expected = experience.num_grasps(self.split, self.only_successful)
            if len(arrays[position]) != expected:
                raise ReleaseFormatError(
                    f"{self.release.root / experience.grasps_file}: {experience.object_id} has "
                    f"{len(arrays[position])} {self.split} samples, objects.parquet says "
                    f"{expected}"
                )
            loaded.append(
                LoadedExperience(experience, arrays[position], self.cloud(experience.index))
            )
        return loaded


def make_batch(
    arrays: GraspArrays,
    experience: np.ndarray,
    clouds: dict[int, np.ndarray],
    object_ids: dict[int, str],
    cloud_mode: CloudMode = "per_batch",
    augmentation: Augmentation | None = None,
    rng: np.random.Generator | None = None,
) -> dict[str, np.ndarray]:
    """The batch (numpy) of gathered ``arrays`` whose rows belong to ``experience``.

    ``clouds`` and ``object_ids`` map each experience index present to its cloud and id.
    ``batch_to_torch`` turns it into the tensors trainers get.
    """
    present, cloud_index = _distinct(experience)
    ids = np.array([object_ids[int(index)] for index in present])[cloud_index]
    points = np.stack([clouds[int(index)] for index in present])
    if cloud_mode == "per_sample":
        points, cloud_index = points[cloud_index], np.arange(len(experience))
    translation, quaternion = arrays.wrist_translation, arrays.wrist_quaternion_wxyz
    if augmentation is not None:
        if rng is None:
            raise ValueError("an augmented batch needs a random generator")
        points, translation, quaternion = augmentation(
            points, cloud_index, translation, quaternion, rng
        )
    return {
        "points": points,
        "cloud_index": cloud_index.astype(np.int64, copy=False),
        "wrist_translation": translation,
        "wrist_quaternion_wxyz": quaternion,
        "joint_angles": arrays.joint_angles,
        "success": arrays.success,
        "experience": experience.astype(np.int64, copy=False),
        "grasp_id": arrays.grasp_id,
        "object_id": ids,
    }


def _distinct(experience: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted distinct values and each sample's index into them.

    An ordered batch is sorted already (one or two experiences): then this is one
    comparison pass instead of ``np.unique``'s sort.
    """
    if len(experience) and np.all(experience[1:] >= experience[:-1]):
        starts = np.concatenate([[True], experience[1:] != experience[:-1]])
        return experience[starts], np.cumsum(starts) - 1
    return np.unique(experience, return_inverse=True)


def batch_to_torch(batch: dict[str, Any]) -> dict[str, Any]:
    """Numeric arrays as tensors (sharing memory unless read-only), string arrays as they are."""
    converted: dict[str, Any] = {}
    for name, value in batch.items():
        if isinstance(value, np.ndarray) and value.dtype.kind not in "US":
            if not (value.flags.writeable and value.flags.c_contiguous):
                value = np.array(value)
            value = torch.from_numpy(value)
        converted[name] = value
    return converted


def split_batch(batch: dict[str, Any]) -> list[dict[str, Any]]:
    """The samples of a batch, in order: tensors are views into the batch's tensors.

    ``points`` is the sample's cloud ``(N, 3)``; samples on one cloud share it, which is
    how ``collate_grasps`` recognises them.
    """
    cloud_rows = batch["cloud_index"].tolist()
    experiences = batch["experience"].tolist()
    successes = batch["success"].tolist()
    grasp_ids, object_ids = batch["grasp_id"].tolist(), batch["object_id"].tolist()
    clouds = list(batch["points"].unbind(0))
    translation = batch["wrist_translation"].unbind(0)
    quaternion = batch["wrist_quaternion_wxyz"].unbind(0)
    joints = batch["joint_angles"].unbind(0)
    return [
        {
            "points": clouds[cloud_rows[i]],
            "wrist_translation": translation[i],
            "wrist_quaternion_wxyz": quaternion[i],
            "joint_angles": joints[i],
            "success": successes[i],
            "grasp_id": grasp_ids[i],
            "object_id": object_ids[i],
            "experience": experiences[i],
        }
        for i in range(len(experiences))
    ]
