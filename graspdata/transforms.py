"""Seed 000's replay augmentation and its reservoir replay buffer (numpy, seeded).

ER-DA (seed 000, §IV-B) augments every minibatch retrieved from the replay buffer with:

- **jitter**: each point moves by Gaussian noise N(0, σ²) per coordinate, clipped to
  ``±t_clip`` (σ = 0.005 m, t_clip = 0.025 m, Table I). Eq. 5 prints ``min(t_clip, n)``;
  the clip is applied on both sides here, as PointNet's ``jitter_point_cloud`` does,
  so the noise stays zero-mean;
- **dropout**: a ratio r ~ U(0, r_max) (r_max = 0.2) of the points is dropped. As in
  PointNet++'s ``random_point_dropout``, a dropped point is replaced by the cloud's first
  point, so every cloud keeps N points and batches stay rectangular;
- **rotation**: R = Rz(γ)·Ry(β)·Rx(α) with α, β, γ ~ U(0, 2π), applied to the cloud *and*
  to the grasp's wrist pose about the object-frame origin (Eq. 6), so the hand keeps
  its relation to the object: p' = R·p, t' = R·t, q' = q_R ⊗ q. Eq. 6 writes row
  vectors (P·R); the column-vector convention here names the matrix actually applied.
  Joint angles θ do not change.

Every function takes an explicit ``np.random.Generator``, so an augmentation is a pure
function of its seed. Arrays are float32 in metres; quaternions are (w, x, y, z) and
come out with w >= 0, the hemisphere the grasp sampler writes.

``ReservoirBuffer`` is the memory update of ER (Vitter 1985, algorithm R): after ``s``
offered samples each one is in the buffer with probability ``capacity / s``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from graspdata.rotations import quaternion_multiply

JITTER_SIGMA_M = 0.005
JITTER_CLIP_M = 0.025
DROPOUT_MAX_RATIO = 0.2


def jitter_points(
    points_m: np.ndarray,
    rng: np.random.Generator,
    sigma_m: float = JITTER_SIGMA_M,
    clip_m: float = JITTER_CLIP_M,
) -> np.ndarray:
    """``points + clip(N(0, σ²), -clip, clip)`` per coordinate (a new array, same dtype)."""
    if sigma_m < 0 or clip_m < 0:
        raise ValueError(f"jitter sigma and clip must be >= 0, got {sigma_m}, {clip_m}")
    points = np.asarray(points_m)
    if sigma_m == 0:
        return points.copy()
    noise = rng.standard_normal(size=points.shape, dtype=np.float32)
    noise *= np.float32(sigma_m)
    np.clip(noise, -clip_m, clip_m, out=noise)
    return (points + noise).astype(points.dtype, copy=False)


def dropout_points(
    points_m: np.ndarray,
    rng: np.random.Generator,
    max_ratio: float = DROPOUT_MAX_RATIO,
    normals: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Drop a U(0, max_ratio) share of each cloud's points, replaced by its first point.

    ``points_m`` is ``(..., N, 3)``; each leading index is one cloud with its own ratio.
    ``normals`` of the same shape are dropped alike. Returns new arrays.
    """
    if not 0.0 <= max_ratio < 1.0:
        raise ValueError(f"dropout max ratio must be in [0, 1), got {max_ratio}")
    points = np.array(points_m)
    lead = points.shape[:-2]
    ratios = rng.random(lead + (1,), dtype=np.float32) * np.float32(max_ratio)
    dropped = rng.random(points.shape[:-1], dtype=np.float32) < ratios
    dropped[..., 0] = False  # the replacement point itself stays
    points[dropped] = np.broadcast_to(points[..., :1, :], points.shape)[dropped]
    if normals is None:
        return points, None
    normals = np.array(normals)
    normals[dropped] = np.broadcast_to(normals[..., :1, :], normals.shape)[dropped]
    return points, normals


class Rotations(NamedTuple):
    """Rotations as matrices ``(n, 3, 3)`` and the same rotations as quaternions ``(n, 4)``."""

    matrices: np.ndarray
    quaternions_wxyz: np.ndarray


def rotations_zyx(angles_xyz_rad: ArrayLike) -> Rotations:
    """R = Rz(γ)·Ry(β)·Rx(α) for rows ``(α, β, γ)`` (rad), as matrices and quaternions."""
    angles = np.asarray(angles_xyz_rad, dtype=np.float64).reshape(-1, 3)
    cos, sin = np.cos(angles), np.sin(angles)
    (ca, cb, cg), (sa, sb, sg) = cos.T, sin.T
    matrices = np.empty((len(angles), 3, 3))
    matrices[:, 0] = np.stack([cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa], axis=1)
    matrices[:, 1] = np.stack([sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa], axis=1)
    matrices[:, 2] = np.stack([-sb, cb * sa, cb * ca], axis=1)
    half = angles / 2
    zeros = np.zeros(len(angles))
    qx = np.stack([np.cos(half[:, 0]), np.sin(half[:, 0]), zeros, zeros], axis=1)
    qy = np.stack([np.cos(half[:, 1]), zeros, np.sin(half[:, 1]), zeros], axis=1)
    qz = np.stack([np.cos(half[:, 2]), zeros, zeros, np.sin(half[:, 2])], axis=1)
    return Rotations(matrices, quaternion_multiply(qz, quaternion_multiply(qy, qx)))


def random_rotations(rng: np.random.Generator, count: int) -> Rotations:
    """``count`` rotations Rz·Ry·Rx with every angle drawn from U(0, 2π) (seed 000, Eq. 6)."""
    return rotations_zyx(rng.uniform(0.0, 2.0 * math.pi, size=(count, 3)))


class PosedClouds(NamedTuple):
    """Clouds ``(M, N, 3)`` and the wrist poses ``(B, 3)``, ``(B, 4)`` of grasps on them."""

    points: np.ndarray
    wrist_translation: np.ndarray
    wrist_quaternion_wxyz: np.ndarray


def rotate_grasps(
    points_m: np.ndarray,
    cloud_index: np.ndarray,
    wrist_translation_m: np.ndarray,
    wrist_quaternion_wxyz: np.ndarray,
    rotations: Rotations,
) -> PosedClouds:
    """Rotate cloud ``c`` by rotation ``c`` and each grasp with its cloud's rotation.

    ``points_m`` is ``(M, N, 3)`` (normals rotate the same way), ``cloud_index[b]`` the
    cloud of grasp ``b``. The rotation is about the object-frame origin, so hand-object
    distances are unchanged.
    """
    points = np.asarray(points_m)
    matrices = rotations.matrices.astype(points.dtype)
    rotated = points @ matrices.transpose(0, 2, 1)
    index = np.asarray(cloud_index)
    translation = np.asarray(wrist_translation_m)
    moved = np.einsum("bij,bj->bi", matrices[index], translation).astype(translation.dtype)
    quaternion = quaternion_multiply(rotations.quaternions_wxyz[index], wrist_quaternion_wxyz)
    quaternion *= np.where(quaternion[:, :1] < 0, -1.0, 1.0)
    return PosedClouds(rotated, moved, quaternion.astype(np.asarray(wrist_quaternion_wxyz).dtype))


@dataclass(frozen=True)
class Augmentation:
    """Seed 000's replay augmentation (Table I defaults); set a part to 0/False to skip it.

    ``Augmentation.rotation_only()`` gives seed 000's "test set with random rotation".
    """

    jitter_sigma_m: float = JITTER_SIGMA_M
    jitter_clip_m: float = JITTER_CLIP_M
    dropout_max_ratio: float = DROPOUT_MAX_RATIO
    rotate: bool = True

    def __post_init__(self) -> None:
        if self.jitter_sigma_m < 0 or self.jitter_clip_m < 0:
            raise ValueError("jitter sigma and clip must be >= 0")
        if not 0.0 <= self.dropout_max_ratio < 1.0:
            raise ValueError(f"dropout max ratio must be in [0, 1), got {self.dropout_max_ratio}")

    @classmethod
    def rotation_only(cls) -> Augmentation:
        """Random rotation of cloud and pose, no jitter and no dropout."""
        return cls(jitter_sigma_m=0.0, dropout_max_ratio=0.0)

    def __call__(
        self,
        points_m: np.ndarray,
        cloud_index: np.ndarray,
        wrist_translation_m: np.ndarray,
        wrist_quaternion_wxyz: np.ndarray,
        rng: np.random.Generator,
    ) -> PosedClouds:
        """Augment clouds ``(M, N, 3)``; grasp ``b`` lies on cloud ``cloud_index[b]``.

        Each cloud gets its own dropout ratio, noise and rotation; grasps that share a
        cloud share its rotation (with one cloud per grasp, every grasp has its own).
        """
        points = np.asarray(points_m)
        if self.dropout_max_ratio > 0:
            points, _ = dropout_points(points, rng, self.dropout_max_ratio)
        if self.jitter_sigma_m > 0:
            points = jitter_points(points, rng, self.jitter_sigma_m, self.jitter_clip_m)
        if not self.rotate:
            return PosedClouds(points, wrist_translation_m, wrist_quaternion_wxyz)
        rotations = random_rotations(rng, points.shape[0])
        return rotate_grasps(
            points, cloud_index, wrist_translation_m, wrist_quaternion_wxyz, rotations
        )


def reservoir_slots(seen: int, count: int, capacity: int, rng: np.random.Generator) -> np.ndarray:
    """Algorithm R's decision for the next ``count`` samples after ``seen`` offered ones.

    Sample number ``t`` (1-based over the whole stream) fills slot ``t - 1`` while the
    buffer is not full; afterwards it draws ``j`` uniformly from ``[0, t)`` and replaces
    slot ``j`` when ``j < capacity``. Returns the slot per sample, -1 for "not kept".
    """
    if capacity < 1 or seen < 0 or count < 0:
        raise ValueError(f"bad reservoir state: capacity {capacity}, seen {seen}, count {count}")
    numbers = seen + np.arange(1, count + 1, dtype=np.int64)
    slots = numbers - 1
    full = numbers > capacity
    if full.any():
        drawn = rng.integers(0, numbers[full])
        slots[full] = np.where(drawn < capacity, drawn, -1)
    return slots


class ReservoirBuffer:
    """A fixed-size replay memory filled by reservoir sampling; rows of named arrays.

    ``add`` takes a batch (a mapping of equal-length arrays or CPU tensors: wrist pose,
    θ, experience index, ...) and keeps each row with algorithm R, vectorised: of two
    rows of one batch that pick the same slot, the later wins, exactly as one-by-one
    insertion would. ``sample`` retrieves rows uniformly at random without replacement
    (ER's random memory retrieval). Store clouds by reference (the experience index),
    not per row: one object's cloud is shared by thousands of its grasps.
    """

    def __init__(self, capacity: int, seed: int = 0) -> None:
        if capacity < 1:
            raise ValueError(f"reservoir capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self.seen = 0
        self._rng = np.random.default_rng(seed)
        self._fields: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return min(self.seen, self.capacity)

    @property
    def fields(self) -> tuple[str, ...]:
        """Names of the stored arrays (fixed by the first ``add``)."""
        return tuple(self._fields)

    def add(self, batch: Mapping[str, Any]) -> None:
        """Offer every row of ``batch`` to the reservoir."""
        arrays = {name: np.asarray(value) for name, value in batch.items()}
        lengths = {len(array) for array in arrays.values()}
        if len(lengths) != 1:
            sizes = {name: len(array) for name, array in arrays.items()}
            raise ValueError(f"batch arrays differ in length: {sizes}")
        if not self._fields:
            self._fields = {
                name: np.empty((self.capacity,) + a.shape[1:], a.dtype)
                for name, a in arrays.items()
            }
        elif set(arrays) != set(self._fields):
            raise ValueError(
                f"batch fields {sorted(arrays)} != buffer fields {sorted(self._fields)}"
            )
        count = lengths.pop()
        slots = reservoir_slots(self.seen, count, self.capacity, self._rng)
        self.seen += count
        kept = np.flatnonzero(slots >= 0)
        # Keep the last row per slot: one-by-one insertion would let it overwrite the others.
        _, last_first = np.unique(slots[kept][::-1], return_index=True)
        rows = kept[::-1][last_first]
        for name, array in arrays.items():
            self._fields[name][slots[rows]] = array[rows]

    def sample(self, batch_size: int) -> dict[str, np.ndarray]:
        """Up to ``batch_size`` distinct stored rows, uniformly at random (copies)."""
        if not len(self):
            raise ValueError("the reservoir is empty")
        rows = self._rng.choice(len(self), size=min(batch_size, len(self)), replace=False)
        return {name: array[rows] for name, array in self._fields.items()}

    def contents(self) -> dict[str, np.ndarray]:
        """Every stored row, in slot order (views)."""
        return {name: array[: len(self)] for name, array in self._fields.items()}

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue the reservoir exactly (rows, count, generator)."""
        return {
            "capacity": self.capacity,
            "seen": self.seen,
            "rng": self._rng.bit_generator.state,
            "fields": {name: array.copy() for name, array in self.contents().items()},
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a ``state_dict`` of a buffer of the same capacity."""
        if state["capacity"] != self.capacity:
            raise ValueError(f"state of capacity {state['capacity']} != {self.capacity}")
        self.seen = int(state["seen"])
        self._rng.bit_generator.state = state["rng"]
        self._fields = {}
        for name, rows in state["fields"].items():
            rows = np.asarray(rows)
            self._fields[name] = np.empty((self.capacity,) + rows.shape[1:], rows.dtype)
            self._fields[name][: len(rows)] = rows
