"""How far the hand reaches from its wrist, for any θ: an upper bound from the model.

A grasp's wrist cannot be farther from the object than the hand reaches, whatever its
joints do. The bound is read from the compiled MJCF, for any hand: walking up from the
leaves, a body's reach is the farthest of its geoms (centre distance plus MuJoCo's
bounding radius ``geom_rbound``) and of its children's reach plus the child's offset.
A hinge or ball joint turns the child about its anchor (``jnt_pos``), which moves a point
of the child by at most twice the anchor's distance from the child's origin (triangle
inequality); a slide joint by at most its largest limit. The bound holds at every joint
angle, so it never refuses a pose the hand could take; it is loose by the fingers' bends.
"""

from __future__ import annotations

import functools
import math

import mujoco
import numpy as np

from graspdata.hands.spec import HandSpec

_TURNING = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_BALL))


@functools.cache
def hand_reach_m(hand: HandSpec) -> float:
    """The largest distance (m) from the wrist (the root body's origin) to any point of
    any of the hand's geoms, at any θ (``math.inf`` where a joint is unbounded)."""
    model = mujoco.MjModel.from_xml_path(str(hand.mjcf_path))
    root = model.body(hand.root_body).id
    reach_m = np.zeros(model.nbody)
    for body in range(model.nbody - 1, root, -1):  # MuJoCo numbers a parent before its children
        if not _descends_from(model, body, root):
            continue
        reach_m[body] = max(reach_m[body], _geoms_reach_m(model, body))
        parent = int(model.body_parentid[body])
        offset_m = float(np.linalg.norm(model.body_pos[body])) + _joints_play_m(model, body)
        reach_m[parent] = max(reach_m[parent], offset_m + reach_m[body])
    return float(max(reach_m[root], _geoms_reach_m(model, root)))


def _geoms_reach_m(model: mujoco.MjModel, body: int) -> float:
    start, count = int(model.body_geomadr[body]), int(model.body_geomnum[body])
    return max(
        (
            float(np.linalg.norm(model.geom_pos[g]) + model.geom_rbound[g])
            for g in range(start, start + count)
        ),
        default=0.0,
    )


def _joints_play_m(model: mujoco.MjModel, body: int) -> float:
    """How far the body's own joints can move a point of it, at most (m)."""
    start, count = int(model.body_jntadr[body]), int(model.body_jntnum[body])
    play_m = 0.0
    for joint in range(start, start + count):
        kind = int(model.jnt_type[joint])
        if kind in _TURNING:
            play_m += 2.0 * float(np.linalg.norm(model.jnt_pos[joint]))
        elif kind == int(mujoco.mjtJoint.mjJNT_SLIDE) and model.jnt_limited[joint]:
            play_m += float(np.max(np.abs(model.jnt_range[joint])))
        else:  # an unlimited slide or a free joint inside the hand: no bound
            return math.inf
    return play_m


def _descends_from(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return False
