"""Where the hand goes: seed 002's three grasp directions and the half-height approach.

The seed perceives the object with the front camera, approaches its half height from
the top, the right or the back, and adds a random ±5 mm position error. Here the
perception is the settled object's bounding box (exact); the approach stops short of
first contact (a kinematic sweep, as in the grasp-validation trial) and the seeded
error then shifts it. Hand axes (``HandSpec``): ``approach_axis`` n (the palm normal,
towards the object), ``reference_axis`` f (towards the fingers) and their cross
product w, the palm's width (towards the thumb). World frame: ``graspdata.tactile.scene``.

- ``back``: the arm reaches from the back of the table; n = +x, w = +z (thumb up), so
  the fingers run horizontally (f = −y) and wrap the object's y extent at half height,
  the thumb opposing them from the near side (this hand's wrap: the object lies across
  the palm's width, in front of the finger bases, as in the sampler's large wrap).
- ``right``: from the robot's right; n = +y, w = +z, f = +x: they wrap the x extent.
- ``top``: palm down, n = −z, fingers along the object's narrower horizontal extent; the
  palm comes down onto the top face (a palm-down hand cannot reach half height) and the
  fingers curl over the far edge.

Side grasps are raised above half height where the hand's lowest collision geom would
otherwise come within ``table_clearance_m`` of the table (a real arm would stop there
too); the plan records the height actually used. The object's centre sits
``aim_offset_m`` along the fingers, further out for objects wide enough to reach the
open thumb. The open thumb is swung wide (``APPROACH_THUMB_FRACTIONS``) so that it passes
beside a standing object instead of landing on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from graspdata.hands.spec import HandSpec
from graspdata.rotations import matrix_to_quat
from graspdata.sampling.grasp_types import GRASP_TYPES
from graspdata.sim.scene import Scene
from graspdata.sim.trial import free_path_distance_m
from graspdata.tactile.protocol import TactileProtocol
from graspdata.tactile.scene import collision_points

DIRECTIONS = ("top", "right", "back")
_SIDE_FRAMES = {  # (palm normal n, palm width w) in the world
    "back": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])),
    "right": (np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
}


@dataclass(frozen=True)
class GraspPlan:
    """World poses of the wrist (root body): before the approach and at the grasp.

    ``grasp_height_m`` is the planned height of the grasp point above the table,
    ``position_error_m`` the error added to it (world x, y, z).
    """

    rotation: np.ndarray
    quat_wxyz: np.ndarray
    pregrasp_pos_m: np.ndarray
    grasp_pos_m: np.ndarray
    grasp_height_m: float
    position_error_m: np.ndarray


# The approach preshape's thumb: spread and proximal flexion at role fraction 0 (for the
# DLR/HIT Hand II, the joints' lower limits). Swung this wide, the open thumb stays within
# 5 cm of the palm centre along the fingers (the sampler's wider open range reaches 7 cm),
# so an object standing in front of the fingers does not meet it on the way in; it sticks
# out along the palm normal instead, beside the object.
APPROACH_THUMB_FRACTIONS = {"spread": 0.0, "proximal": 0.0}


def preshape_theta(
    hand: HandSpec, grasp_type: str, phase: str, thumb_fractions: dict[str, float] | None = None
) -> np.ndarray:
    """θ at the middle of a preshape family's ``pre`` or ``target`` ranges (coupled).

    The sampler draws from these ranges; a repeated protocol uses their midpoints so
    every trial closes the same way, as the seed's position loop does.
    ``thumb_fractions`` overrides the thumb's roles (role -> role fraction).
    """
    roles = hand.require_grasp_roles()
    theta = hand.rest_theta()
    family = GRASP_TYPES[grasp_type]
    for finger in hand.finger_names:
        preshape = family.finger_preshape(finger, roles.thumb, roles.fingers)
        for role, (low, high) in getattr(preshape, phase).items():
            fraction = 0.5 * (low + high)
            if finger == roles.thumb and thumb_fractions and role in thumb_fractions:
                fraction = thumb_fractions[role]
            hand.set_role(theta, finger, role, fraction)
    return hand.clip_to_limits(hand.enforce_coupling(theta))


def direction_axes(direction: str, extents_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(palm normal n, fingers f) in the world for ``direction``."""
    if direction in _SIDE_FRAMES:
        normal, width = _SIDE_FRAMES[direction]
        return normal, np.cross(normal, width)
    if direction != "top":
        raise ValueError(f"unknown direction {direction!r}; expected one of {DIRECTIONS}")
    normal = np.array([0.0, 0.0, -1.0])
    fingers = (
        np.array([1.0, 0.0, 0.0]) if extents_m[0] <= extents_m[1] else np.array([0.0, 1.0, 0.0])
    )
    return normal, fingers


def hand_rotation(hand: HandSpec, normal: np.ndarray, fingers: np.ndarray) -> np.ndarray:
    """World-from-hand rotation putting the palm normal on ``normal`` and fingers on ``fingers``."""
    approach, reference = np.asarray(hand.approach_axis), np.asarray(hand.reference_axis)
    in_hand = np.column_stack([approach, reference, np.cross(approach, reference)])
    in_world = np.column_stack([normal, fingers, np.cross(normal, fingers)])
    return in_world @ in_hand.T


def lowest_point_m(
    scene: Scene,
    scratch: mujoco.MjData,
    rotation: np.ndarray,
    grasp_point_in_hand_m: np.ndarray,
    theta: np.ndarray,
    geom_ids: np.ndarray,
) -> float:
    """Lowest z of ``geom_ids`` relative to the grasp point, the hand at ``theta``.

    Kinematics only, in ``scratch`` (its hand state is overwritten).
    """
    model, adr = scene.model, scene.root_qpos_adr
    scratch.qpos[adr : adr + 3] = -rotation @ grasp_point_in_hand_m
    scratch.qpos[adr + 3 : adr + 7] = matrix_to_quat(rotation)
    scratch.qpos[scene.joint_qpos_adr] = theta
    mujoco.mj_kinematics(model, scratch)
    return float(collision_points(model, scratch, geom_ids)[:, 2].min())


def thumb_reach_m(scene: Scene, scratch: mujoco.MjData, theta: np.ndarray) -> float:
    """How far the thumb's moving links reach along the fingers from the palm centre at ``theta``.

    Kinematics in ``scratch`` (its hand state is overwritten); the thumb is the hand's
    first finger and its base cover, which stays at the palm, is left out.
    """
    hand, model = scene.hand, scene.model
    links = dict(hand.finger_bodies)[hand.finger_names[0]][1:]
    bodies = [model.body(name).id for name in links]
    geoms = np.flatnonzero(np.isin(model.geom_bodyid, bodies) & (scene.geom_part >= 0))
    adr = scene.root_qpos_adr
    scratch.qpos[adr : adr + 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    scratch.qpos[scene.joint_qpos_adr] = theta
    mujoco.mj_kinematics(model, scratch)
    along = collision_points(model, scratch, geoms) @ np.asarray(hand.reference_axis)
    return float(along.max() - np.dot(hand.palm_pos_m, hand.reference_axis))


def side_grasp_height_m(
    scene: Scene,
    scratch: mujoco.MjData,
    protocol: TactileProtocol,
    rotation: np.ndarray,
    grasp_point_in_hand_m: np.ndarray,
    object_top_m: float,
    thetas: list[np.ndarray],
) -> float:
    """Half the object's height, raised where the hand's lowest collision point would come
    within ``table_clearance_m`` of the table at any θ of ``thetas`` (side grasps)."""
    lowest_hand = min(
        lowest_point_m(scene, scratch, rotation, grasp_point_in_hand_m, t, scene.hand_geom_ids)
        for t in thetas
    )
    return max(object_top_m / 2, protocol.table_clearance_m - lowest_hand)


def _touches(scene: Scene, scratch: mujoco.MjData, table_geom_id: int) -> bool:
    """Whether a hand collision geom touches the object or the table (kinematics + collision)."""
    mujoco.mj_kinematics(scene.model, scratch)
    mujoco.mj_collision(scene.model, scratch)
    if scratch.ncon == 0:
        return False
    geoms = scratch.contact.geom
    other = np.where(scene.geom_part[geoms[:, 0]] >= 0, geoms[:, 1], geoms[:, 0])
    is_hand = (scene.geom_part[geoms] >= 0).any(axis=1)
    return bool((is_hand & (scene.geom_is_object[other] | (other == table_geom_id))).any())


def plan_grasp(
    scene: Scene,
    scratch: mujoco.MjData,
    table_geom_id: int,
    protocol: TactileProtocol,
    direction: str,
    thumb_reach_m: float,
    bbox_min_m: np.ndarray,
    bbox_max_m: np.ndarray,
    error_m: np.ndarray,
    thetas: list[np.ndarray],
) -> GraspPlan:
    """The wrist poses for ``direction`` around the object's world bounding box.

    ``scratch`` holds the settled object (its qpos is used, the hand's is overwritten).
    The hand starts ``approach_distance_m`` from the box with the object's centre at
    ``aim_offset_m`` along its fingers, at half height (side grasps are raised so the
    hand clears the table at every θ of ``thetas``). The approach stops
    ``approach_clearance_m`` short of first contact (a kinematic sweep with the open
    hand, as the grasp-validation trial does); the seeded ``error_m`` then shifts the
    whole approach, as a misplaced object would.
    """
    hand = scene.hand
    extents = bbox_max_m - bbox_min_m
    normal, fingers = direction_axes(direction, extents)
    rotation = hand_rotation(hand, normal, fingers)
    quat = matrix_to_quat(rotation)
    half_along_normal = float(np.abs(extents / 2 @ normal))
    start_depth = half_along_normal + protocol.approach_distance_m
    half_along_fingers = float(np.abs(extents / 2 @ fingers))
    aim = max(
        protocol.aim_offset_m, thumb_reach_m + protocol.thumb_clearance_m + half_along_fingers
    )
    point_in_hand = (
        np.asarray(hand.palm_pos_m)
        + aim * np.asarray(hand.reference_axis)
        + start_depth * np.asarray(hand.approach_axis)
    )
    centre = 0.5 * (bbox_min_m + bbox_max_m)
    height = float(centre[2])  # half height of an object standing on the table (z = 0)
    if direction != "top":
        height = side_grasp_height_m(
            scene, scratch, protocol, rotation, point_in_hand, float(bbox_max_m[2]), thetas
        )
    start = np.array([centre[0], centre[1], height]) - rotation @ point_in_hand
    adr = scene.root_qpos_adr
    scratch.qpos[scene.joint_qpos_adr] = thetas[0]
    scratch.qpos[adr + 3 : adr + 7] = quat

    def touches_at(distance_m: float) -> bool:
        scratch.qpos[adr : adr + 3] = start + distance_m * normal
        return _touches(scene, scratch, table_geom_id)

    free_m = free_path_distance_m(
        touches_at, start_depth, protocol.sweep_step_m, protocol.sweep_resolution_m
    )
    if free_m < start_depth:
        free_m = max(0.0, free_m - protocol.approach_clearance_m)
    return GraspPlan(
        rotation=rotation,
        quat_wxyz=quat,
        pregrasp_pos_m=start + error_m,
        grasp_pos_m=start + free_m * normal + error_m,
        grasp_height_m=height,
        position_error_m=np.asarray(error_m, dtype=float),
    )
