"""Grasp candidates: a wrist pose and two joint configurations per candidate.

A candidate's palm faces a surface point of the object from a distance along the
point's outward normal (the FFHNet scheme used for the published DLR/HIT Hand II
dataset), its fingers start across the object's long axis (or at a random roll),
with roll and tilt jitter; its joints come from a preshape family
(``grasp_types``). The stored pre-grasp is ``approach_offset_m`` further back along
the palm normal: the validation trial sweeps it forward until just before first
contact, so closing starts from a contact-free, nearby pose. Poses are in the object
frame (origin at the centre of mass).

Candidate ``i`` of an object depends only on (seed, object_id, i), so a larger
``candidates_per_object`` extends a smaller one. Every number is rounded to
float32 *before* it is used, so the values stored in a release are exactly the
values that were simulated and a replay from the release is bit-identical.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.config import SampleStageConfig
from graspdata.hands import HandSpec
from graspdata.rotations import axis_angle_matrix, matrix_to_quat
from graspdata.sampling.grasp_types import GRASP_TYPES, GraspType


@dataclass(frozen=True)
class GraspCandidate:
    """One pre-grasp to simulate. Lengths in m, angles in rad, quaternions w-x-y-z."""

    grasp_id: str
    object_id: str
    candidate_index: int
    seed: int
    grasp_type: str
    pregrasp_wrist_translation: np.ndarray  # (3,) object frame
    pregrasp_wrist_quaternion_wxyz: np.ndarray  # (4,)
    pregrasp_joint_angles: np.ndarray  # (n_joints,) θ order of the hand
    target_joint_angles: np.ndarray  # (n_joints,)
    surface_point_index: int
    sample_attempts: int
    pregrasp_collision_free: bool


CollisionTest = Callable[[GraspCandidate], bool]


def grasp_id(object_id: str, candidate_index: int) -> str:
    """The stable id of a candidate (and of the grasp record it becomes)."""
    return f"{object_id}-{candidate_index:06d}"


def object_key(object_id: str) -> int:
    """A 32-bit integer from an object id, to seed per-object random streams."""
    return int.from_bytes(hashlib.sha256(object_id.encode()).digest()[:4], "little")


def principal_axis(points: np.ndarray) -> np.ndarray:
    """Unit direction of largest spread of a point cloud (the object's long axis)."""
    centred = np.asarray(points, dtype=np.float64) - np.mean(points, axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    axis = vectors[:, -1]
    return axis * np.sign(axis[np.argmax(np.abs(axis))])  # sign-stable across platforms


def _float32(values: np.ndarray | Sequence[float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float32).astype(np.float64)


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def _perpendicular(axis: np.ndarray, hint: np.ndarray) -> np.ndarray | None:
    """``hint`` made perpendicular to ``axis``, or None when they are nearly parallel."""
    projected = hint - np.dot(hint, axis) * axis
    norm = np.linalg.norm(projected)
    return projected / norm if norm > 1e-3 else None


def palm_rotation(
    approach: np.ndarray, long_axis: np.ndarray, config: SampleStageConfig, rng: np.random.Generator
) -> np.ndarray:
    """Palm frame (columns x = towards the fingers, y, z = approach) with jitter."""
    reference = None
    if rng.random() < config.aligned_roll_fraction:
        across = np.cross(approach, long_axis)  # fingers wrap around the long axis
        reference = _perpendicular(approach, across) if np.linalg.norm(across) > 1e-3 else None
    while reference is None:
        reference = _perpendicular(approach, rng.normal(size=3))
    if rng.random() < 0.5:
        reference = -reference  # thumb on either side
    frame = np.column_stack([reference, np.cross(approach, reference), approach])
    roll = rng.uniform(-config.roll_jitter_rad, config.roll_jitter_rad)
    pitch, yaw = rng.uniform(-config.tilt_jitter_rad, config.tilt_jitter_rad, size=2)
    local = (
        axis_angle_matrix(np.array([0.0, 0.0, 1.0]), roll)
        @ axis_angle_matrix(np.array([0.0, 1.0, 0.0]), pitch)
        @ axis_angle_matrix(np.array([1.0, 0.0, 0.0]), yaw)
    )
    return frame @ local


def wrist_pose_from_palm(
    palm_position_m: np.ndarray, palm_rotation_matrix: np.ndarray, hand: HandSpec
) -> tuple[np.ndarray, np.ndarray]:
    """Wrist (root body) translation and w-x-y-z quaternion that put the palm frame there."""
    palm_in_wrist = np.zeros(9)
    mujoco.mju_quat2Mat(palm_in_wrist, np.asarray(hand.palm_quat_wxyz, dtype=np.float64))
    wrist_rotation = palm_rotation_matrix @ palm_in_wrist.reshape(3, 3).T
    wrist_translation = palm_position_m - wrist_rotation @ np.asarray(hand.palm_pos_m)
    return wrist_translation, matrix_to_quat(wrist_rotation, positive_w=True)


def _joint_vector(
    hand: HandSpec, grasp_type: GraspType, rng: np.random.Generator, phase: str
) -> np.ndarray:
    """θ for one phase (``pre`` or ``target``): a role fraction per digit, coupled."""
    roles = hand.require_grasp_roles()
    theta = hand.rest_theta()
    for finger in hand.finger_names:
        preshape = grasp_type.finger_preshape(finger, roles.thumb, roles.fingers)
        ranges = getattr(preshape, phase)
        for role, (low, high) in ranges.items():
            hand.set_role(theta, finger, role, rng.uniform(low, high))
    return hand.clip_to_limits(hand.enforce_coupling(theta))


def _grasp_type_choice(config: SampleStageConfig) -> tuple[list[str], np.ndarray]:
    names = sorted(config.grasp_types)
    weights = np.array([config.grasp_types[n] for n in names], dtype=np.float64)
    return names, weights / weights.sum()


def draw_candidate(
    object_id: str,
    candidate_index: int,
    attempt: int,
    points: np.ndarray,
    normals: np.ndarray,
    long_axis: np.ndarray,
    hand: HandSpec,
    config: SampleStageConfig,
    seed: int,
) -> GraspCandidate:
    """One candidate, a pure function of its arguments (``attempt`` re-draws it)."""
    sequence = np.random.SeedSequence([seed, object_key(object_id), candidate_index, attempt])
    rng = np.random.default_rng(sequence)
    names, probabilities = _grasp_type_choice(config)
    grasp_type = GRASP_TYPES[names[int(rng.choice(len(names), p=probabilities))]]
    point_index = int(rng.integers(len(points)))
    normal = _unit(np.asarray(normals[point_index], dtype=np.float64))
    low, high = config.palm_distance_m
    distance = rng.uniform(low, high) + rng.uniform(
        -config.distance_noise_m, config.distance_noise_m
    )
    palm_position = np.asarray(points[point_index], dtype=np.float64) + max(distance, 0.0) * normal
    rotation = palm_rotation(-normal, long_axis, config, rng)
    palm_position = (
        palm_position
        - config.aim_offset_m * rotation[:, 0]  # the point faces the fingers, not the palm centre
        - config.approach_offset_m * rotation[:, 2]  # back off; the trial's sweep closes in
    )
    translation, quaternion = wrist_pose_from_palm(palm_position, rotation, hand)
    return GraspCandidate(
        grasp_id=grasp_id(object_id, candidate_index),
        object_id=object_id,
        candidate_index=candidate_index,
        seed=int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1)),
        grasp_type=grasp_type.name,
        pregrasp_wrist_translation=_float32(translation),
        pregrasp_wrist_quaternion_wxyz=_float32(quaternion),
        pregrasp_joint_angles=_float32(_joint_vector(hand, grasp_type, rng, "pre")),
        target_joint_angles=_float32(_joint_vector(hand, grasp_type, rng, "target")),
        surface_point_index=point_index,
        sample_attempts=attempt + 1,
        pregrasp_collision_free=True,
    )


def sample_candidates(
    object_id: str,
    points: np.ndarray,
    normals: np.ndarray,
    hand: HandSpec,
    config: SampleStageConfig,
    seed: int,
    collides: CollisionTest | None = None,
) -> list[GraspCandidate]:
    """``config.candidates_per_object`` candidates whose pre-grasps avoid the object.

    A candidate whose pre-grasp collides is re-drawn up to
    ``max_attempts_per_candidate`` times; if every draw collides, the last one is
    kept with ``pregrasp_collision_free=False`` so the candidate count (and hence
    the object's yield) stays exact and the trial records ``pregrasp_collision``.
    """
    long_axis = principal_axis(points)
    candidates = []
    for index in range(config.candidates_per_object):
        for attempt in range(config.max_attempts_per_candidate):
            candidate = draw_candidate(
                object_id, index, attempt, points, normals, long_axis, hand, config, seed
            )
            if collides is None or not collides(candidate):
                break
        else:
            candidate = _mark_colliding(candidate)
        candidates.append(candidate)
    return candidates


def _mark_colliding(candidate: GraspCandidate) -> GraspCandidate:
    from dataclasses import replace

    return replace(candidate, pregrasp_collision_free=False)
