"""Kinematic hand-object collision tests (no dynamics): is a pre-grasp free of the object?

The hand is placed at a wrist pose with a joint configuration, MuJoCo's collision
detection runs once (``mj_fwdPosition``), and any hand-object contact deeper than a
tolerance counts as a collision. This uses the same collision geometry as the trials,
so a pre-grasp that passes here starts the trial free of the object.
"""

from __future__ import annotations

import mujoco
import numpy as np

from graspdata.hands.assembly import (
    OBJECT_BODY,
    OBJECT_PREFIX,
    colliding_geoms,
    hand_object_spec,
    subtree_geoms,
)
from graspdata.hands.spec import HandSpec
from graspdata.trial_params import PREGRASP_TOLERANCE_M

# Deepest hand-object overlap a pre-grasp may have (m): one value for the sampler's
# rejection and the trial's check, so nothing the sampler accepts is rejected later.


class PregraspCollisionChecker:
    """Tests hand poses against one object, reusing one compiled model."""

    def __init__(
        self,
        hand: HandSpec,
        object_spec: mujoco.MjSpec,
        tolerance_m: float = PREGRASP_TOLERANCE_M,
    ) -> None:
        self.hand = hand
        self.tolerance_m = tolerance_m
        self.model = hand_object_spec(hand, object_spec).compile()
        self.data = mujoco.MjData(self.model)
        root_joint = self.model.joint(hand.root_joint)
        self._root_qpos = int(root_joint.qposadr[0])
        self._joint_qpos = np.array([self.model.joint(n).qposadr[0] for n in hand.joint_names])
        colliding = colliding_geoms(self.model)
        hand_body = self.model.body(hand.root_body).id
        self._hand_geoms = subtree_geoms(self.model, hand_body) & colliding
        object_body = self.model.body(OBJECT_PREFIX + OBJECT_BODY).id
        self._object_geoms = subtree_geoms(self.model, object_body) & colliding

    def penetration_m(
        self,
        wrist_translation_m: np.ndarray,
        wrist_quaternion_wxyz: np.ndarray,
        joint_angles_rad: np.ndarray,
    ) -> float:
        """Deepest hand-object penetration at this pose (m, 0 when apart)."""
        data = self.data
        mujoco.mj_resetData(self.model, data)
        data.qpos[self._root_qpos : self._root_qpos + 3] = wrist_translation_m
        data.qpos[self._root_qpos + 3 : self._root_qpos + 7] = wrist_quaternion_wxyz
        data.qpos[self._joint_qpos] = joint_angles_rad
        mujoco.mj_fwdPosition(self.model, data)
        deepest = 0.0
        for contact in data.contact[: data.ncon]:
            g1, g2 = contact.geom
            if (self._hand_geoms[g1] and self._object_geoms[g2]) or (
                self._hand_geoms[g2] and self._object_geoms[g1]
            ):
                deepest = max(deepest, -float(contact.dist))
        return deepest

    def collides(
        self,
        wrist_translation_m: np.ndarray,
        wrist_quaternion_wxyz: np.ndarray,
        joint_angles_rad: np.ndarray,
    ) -> bool:
        """True when the hand at this pose penetrates the object beyond the tolerance."""
        depth = self.penetration_m(wrist_translation_m, wrist_quaternion_wxyz, joint_angles_rad)
        return depth > self.tolerance_m
