"""``Experience.dataset(split)``: one experience's grasps as a map-style torch Dataset.

For CL libraries that want map-style datasets per experience (Avalanche's
``benchmark_from_datasets`` wraps any ``__getitem__``/``__len__`` dataset). Item ``i``
is the ``i``-th selected grasp of the split in release order (``candidate_index``
order), as the same sample dict the stream yields; every item's ``points`` is the one
cloud tensor of the experience, so ``collate_grasps`` sends it once per batch (so
copy ``points`` before changing it in place; the other tensors are the item's own). The
data is read on first access in each process, so the dataset pickles small for
DataLoader workers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from torch.utils.data import Dataset

from graspdata.stream.batches import ExperienceReader, batch_to_torch, make_batch

if TYPE_CHECKING:
    from graspdata.release.reader import Experience


class ExperienceDataset(Dataset):
    """Map-style dataset of one experience's grasps of one split."""

    def __init__(self, experience: Experience, split: str, only_successful: bool = True) -> None:
        self.experience = experience
        self.split = split
        self.only_successful = only_successful
        self._length = experience.num_grasps(split, only_successful)
        self._batch: dict[str, Any] | None = None

    def __len__(self) -> int:
        return self._length

    def _load(self) -> dict[str, Any]:
        if self._batch is None:
            release = self.experience.release
            reader = ExperienceReader(release, self.split, self.only_successful)
            loaded = reader.load(self.experience)
            rows = np.arange(len(loaded.arrays))
            arrays = make_batch(
                loaded.arrays.take(rows),
                np.full(len(rows), self.experience.index, dtype=np.int64),
                {self.experience.index: loaded.points},
                {self.experience.index: self.experience.object_id},
            )
            self._batch = batch_to_torch(arrays)
        return self._batch

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not -self._length <= index < self._length:
            raise IndexError(f"index {index} outside {self._length} samples")
        batch = self._load()
        return {
            "points": batch["points"][0],  # shared by every item: copy before changing it
            # a grasp's own values are copies: an in-place change stays in that item
            "wrist_translation": batch["wrist_translation"][index].clone(),
            "wrist_quaternion_wxyz": batch["wrist_quaternion_wxyz"][index].clone(),
            "joint_angles": batch["joint_angles"][index].clone(),
            "success": bool(batch["success"][index]),
            "grasp_id": str(batch["grasp_id"][index]),
            "object_id": self.experience.object_id,
            "experience": self.experience.index,
        }

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_batch": None}
