"""How varied a set of grasps is: preshape families, approach directions, joint angles.

Three figures, each per object and over all objects, so that a faster sampler can be
shown not to have bought its yield with sameness:

- **grasp types**: how often each preshape family (``grasp_type``) occurs;
- **approach coverage**: the share of 20 equal-area cells of the sphere of palm normals,
  in the object frame, that hold at least one grasp. The cells are the faces of a regular
  icosahedron projected onto the sphere; a direction belongs to the face whose centre is
  nearest, which for a regular polyhedron is the face it passes through;
- **joint entropy** (DexGraspNet's H_j): per joint, the entropy (nats) of the histogram
  of its angles over 100 equal bins of the joint's range, then the mean over the hand's
  independent joints (``entropy_joints``: the actuated ones with a range; a follower of a
  coupling repeats its leader's histogram and would count that joint twice). 0: every
  grasp has the same θ; ln 100 = 4.6 at most.
"""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import trimesh

from graspdata.hands.spec import HandSpec
from graspdata.rotations import rotate

ENTROPY_BINS = 100
APPROACH_CELLS = 20


def joint_entropy(theta: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> list[float]:
    """Per joint: entropy (nats) of ``theta``'s histogram over ``ENTROPY_BINS`` bins."""
    entropies = []
    for j in range(len(lower)):
        if len(theta) == 0 or upper[j] <= lower[j]:
            entropies.append(0.0)
            continue
        inside = np.clip(theta[:, j], lower[j], upper[j])  # as simulated (clipped on entry)
        counts, _ = np.histogram(inside, ENTROPY_BINS, range=(lower[j], upper[j]))
        p = counts[counts > 0] / counts.sum()
        entropies.append(float(-(p * np.log(p)).sum()))
    return entropies


def entropy_joints(hand: HandSpec) -> list[int]:
    """Indices of the joints the mean entropy is taken over: actuated, with a range.

    Coupled followers are left out (their angle is their leader's times a ratio, so
    their histogram adds no diversity of its own), and so are joints without a range.
    """
    lower, upper = hand.joint_limits_rad
    actuated = set(hand.actuated_joint_names)
    return [
        index
        for index, name in enumerate(hand.joint_names)
        if name in actuated and upper[index] > lower[index]
    ]


def mean_entropy(entropies: Sequence[float], joints: Sequence[int]) -> float:
    """Mean of the per-joint ``entropies`` over ``joints`` (0 when there are none)."""
    return float(np.mean([entropies[j] for j in joints])) if joints and entropies else 0.0


@functools.cache
def _cell_centres() -> np.ndarray:
    """Unit centres of the 20 faces of a regular icosahedron (one row per cell)."""
    centres = np.asarray(trimesh.creation.icosahedron().triangles_center)
    return centres / np.linalg.norm(centres, axis=1, keepdims=True)


def approach_cells(directions: np.ndarray) -> np.ndarray:
    """The cell (0-19) each direction (rows, any length > 0) falls in."""
    directions = np.asarray(directions, dtype=float).reshape(-1, 3)
    return np.argmax(directions @ _cell_centres().T, axis=1)


def palm_normals(hand: HandSpec, wrist_quats_wxyz: np.ndarray) -> np.ndarray:
    """The palm normal (the hand's approach axis) of each wrist rotation, in the object frame."""
    axis = np.asarray(hand.approach_axis, dtype=float)
    return np.stack([rotate(q, axis) for q in np.asarray(wrist_quats_wxyz, dtype=float)])


def diversity(
    grasp_types: Sequence[str],
    wrist_quats_wxyz: np.ndarray,
    theta_rad: np.ndarray,
    hand: HandSpec,
) -> dict[str, Any]:
    """The three figures of one set of grasps (an object's, or all of them)."""
    n = len(grasp_types)
    lower, upper = hand.joint_limits_rad
    theta = np.asarray(theta_rad, dtype=float).reshape(n, len(lower))
    cells = approach_cells(palm_normals(hand, wrist_quats_wxyz)) if n else np.array([], int)
    entropies = joint_entropy(theta, np.asarray(lower), np.asarray(upper))
    return {
        "n_grasps": n,
        "grasp_types": dict(sorted(Counter(grasp_types).items())),
        "approach_coverage": len(set(cells.tolist())) / APPROACH_CELLS,
        # undefined without a grasp: 0 nats would say every grasp has the same θ
        "joint_entropy_nats_mean": mean_entropy(entropies, entropy_joints(hand)) if n else None,
    }


def diversity_by_object(rows: Sequence[Mapping[str, Any]], hand: HandSpec) -> dict[str, Any]:
    """Per object and overall, the figures of the grasps in ``rows`` (trial or grasp rows).

    Rows need ``object_id``, ``grasp_type``, ``wrist_quaternion_wxyz`` and ``joint_angles``
    (the settled grasp); pass the successes to measure what a dataset releases.
    """

    def of(subset: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
        n_joints = len(hand.joint_names)
        return diversity(
            [r["grasp_type"] for r in subset],
            np.asarray([r["wrist_quaternion_wxyz"] for r in subset], dtype=float).reshape(-1, 4),
            np.asarray([r["joint_angles"] for r in subset], dtype=float).reshape(-1, n_joints),
            hand,
        )

    objects = sorted({r["object_id"] for r in rows})
    return {
        "overall": of(rows),
        "per_object": {o: of([r for r in rows if r["object_id"] == o]) for o in objects},
    }
