"""Which way each joint closes the hand, measured on the model, for any hand.

A generated grasp gives the final θ; to approach and close like the validation trial,
the hand must first open. Which joints open, and toward which limit, is read from the
kinematics rather than from joint names: with every joint at mid-range, each actuated
joint is moved from its lower to its upper limit (its coupled followers with it) and its
finger's tip is watched in the wrist frame. A joint whose tip moves more along the palm
normal (``approach_axis``) than sideways across the palm is a *flexion* joint: it closes
toward the limit that brings the tip nearer the grasp centre, ``GRASP_CENTRE_M`` in front
of the palm (a curling finger's tip first rises along the normal, then comes back toward
the palm: the distance to the centre falls all the way). Every other joint (spread,
opposition) keeps its value when the hand opens.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from graspdata.hands.spec import HandSpec

GRASP_CENTRE_M = 0.05  # in front of the palm, along its normal: where a held object sits


@functools.cache
def _opening(hand: HandSpec) -> tuple[tuple[int, ...], tuple[str | None, ...]]:
    """(closing direction, finger) of every joint of θ."""
    model = mujoco.MjModel.from_xml_path(str(hand.mjcf_path))
    data = mujoco.MjData(model)
    lower, upper = hand.joint_limits_rad
    approach = np.asarray(hand.approach_axis)
    sideways = np.cross(approach, np.asarray(hand.reference_axis))
    root = model.body(hand.root_body).id
    qpos_adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in hand.joint_names]
    tips = dict(
        zip(hand.finger_names, (model.site(s).id for s in hand.fingertip_sites), strict=True)
    )
    centre = np.asarray(hand.palm_pos_m) + GRASP_CENTRE_M * approach

    def tip_in_wrist(theta: np.ndarray, finger: str) -> np.ndarray:
        data.qpos[qpos_adr] = hand.enforce_coupling(theta)
        mujoco.mj_kinematics(model, data)
        rotation = data.xmat[root].reshape(3, 3)
        return rotation.T @ (data.site_xpos[tips[finger]] - data.xpos[root])

    middle = 0.5 * (lower + upper)
    directions = [0] * hand.n_joints
    fingers: list[str | None] = []
    for name in hand.joint_names:
        finger = hand.finger_of_body(model.body(int(model.jnt_bodyid[model.joint(name).id])).name)
        fingers.append(finger if finger in tips else None)
    for name in hand.actuated_joint_names:
        index = hand.joint_index(name)
        finger = fingers[index]
        if finger is None:
            continue
        low, high = middle.copy(), middle.copy()
        low[index], high[index] = lower[index], upper[index]
        tip_low, tip_high = tip_in_wrist(low, finger), tip_in_wrist(high, finger)
        moved = tip_high - tip_low
        if abs(moved @ approach) > abs(moved @ sideways):
            nearer = np.linalg.norm(tip_high - centre) < np.linalg.norm(tip_low - centre)
            directions[index] = 1 if nearer else -1
    for coupling in hand.couplings:  # a follower closes with its leader
        leader = directions[hand.joint_index(coupling.leader)]
        directions[hand.joint_index(coupling.follower)] = int(np.sign(coupling.ratio)) * leader
    return tuple(directions), tuple(fingers)


def closing_directions(hand: HandSpec) -> np.ndarray:
    """Per joint of θ: +1 (raising it closes the hand), -1 (lowering it does), 0 (neither)."""
    return np.array(_opening(hand)[0], dtype=np.int8)


def joint_fingers(hand: HandSpec) -> tuple[str | None, ...]:
    """The finger each joint of θ moves (None for a joint of no finger)."""
    return _opening(hand)[1]
