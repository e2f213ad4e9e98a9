"""Collate per-sample stream or dataset samples into the batch layout of the package.

``collate_grasps`` sends each cloud once per batch: samples that share a cloud tensor
(all samples of one experience do, in the stream and in ``Experience.dataset``) get one
row of ``points`` and point to it with ``cloud_index``. Torch's default collate would
stack an ``(N, 3)`` cloud per sample instead, B times the memory and copying;
``collate_grasps_stacked_clouds`` does that on purpose, for models that want it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

_POSE_FIELDS = ("wrist_translation", "wrist_quaternion_wxyz", "joint_angles")


def _fields(samples: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    if not samples:
        raise ValueError("cannot collate an empty batch")
    batch: dict[str, Any] = {name: torch.stack([s[name] for s in samples]) for name in _POSE_FIELDS}
    batch["success"] = torch.tensor([bool(s["success"]) for s in samples])
    batch["experience"] = torch.tensor([int(s["experience"]) for s in samples], dtype=torch.int64)
    batch["grasp_id"] = np.array([s["grasp_id"] for s in samples])
    batch["object_id"] = np.array([s["object_id"] for s in samples])
    return batch


def collate_grasps(samples: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A batch with each distinct cloud once: ``points`` ``(M, N, 3)`` and ``cloud_index``."""
    rows: dict[tuple[int, tuple[int, ...]], int] = {}
    clouds: list[torch.Tensor] = []
    cloud_index = []
    for sample in samples:
        points = sample["points"]
        key = (points.data_ptr(), tuple(points.shape))
        if key not in rows:
            rows[key] = len(clouds)
            clouds.append(points)
        cloud_index.append(rows[key])
    batch = _fields(samples)
    batch["points"] = torch.stack(clouds)
    batch["cloud_index"] = torch.tensor(cloud_index, dtype=torch.int64)
    return batch


def collate_grasps_stacked_clouds(samples: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """A batch with one cloud per sample: ``points`` ``(B, N, 3)``, ``cloud_index = 0..B-1``."""
    batch = _fields(samples)
    batch["points"] = torch.stack([s["points"] for s in samples])
    batch["cloud_index"] = torch.arange(len(samples), dtype=torch.int64)
    return batch


def batch_to_numpy(batch: Mapping[str, Any]) -> dict[str, Any]:
    """Tensors as numpy arrays (no copy), as ``PackedBatches.pack`` takes them."""
    return {k: v.numpy() if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
