"""A hand and an object in one MuJoCo model: the base of every hand-object scene.

The object is any ``MjSpec`` whose body ``object`` has one free joint and collision
geoms (a test primitive, or an object folder's ``object.xml``); it is copied and
attached under ``OBJECT_PREFIX`` so its names never clash with the hand's. Sampling
uses the bare assembly for kinematic pre-grasp checks; simulation adds its
numerical settings on top.
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspdata.hands.spec import HandSpec

OBJECT_BODY = "object"
OBJECT_PREFIX = "object/"


def check_object_spec(object_spec: mujoco.MjSpec) -> None:
    """Raise ``ValueError`` unless the spec has body ``object`` with a free joint and geoms."""
    body = object_spec.body(OBJECT_BODY)
    if body is None:
        raise ValueError(f"object spec has no body named {OBJECT_BODY!r}")
    joints = body.joints
    if len(joints) != 1 or joints[0].type != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"body {OBJECT_BODY!r} must have exactly one free joint")
    if not any(g.contype or g.conaffinity for g in body.geoms):
        raise ValueError(f"body {OBJECT_BODY!r} has no collision geom")


def hand_object_spec(hand: HandSpec, object_spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """The hand's spec with a copy of ``object_spec`` attached at the world origin."""
    check_object_spec(object_spec)
    spec = hand.load_mjspec()
    spec.attach(object_spec.copy(), frame=spec.worldbody.add_frame(), prefix=OBJECT_PREFIX)
    return spec


def subtree_geoms(model: mujoco.MjModel, root_body_id: int) -> np.ndarray:
    """Boolean mask over geoms: the geoms of ``root_body_id`` and its descendants."""
    inside = np.zeros(model.nbody, dtype=bool)
    inside[root_body_id] = True
    for body_id in range(root_body_id + 1, model.nbody):  # parents precede children
        inside[body_id] = inside[int(model.body_parentid[body_id])]
    return inside[model.geom_bodyid]


def colliding_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Boolean mask over geoms: those that collide (a contype or conaffinity bit set)."""
    return (model.geom_contype != 0) | (model.geom_conaffinity != 0)
