"""The hand's reach from its wrist: an upper bound at every θ, and close to the real one."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from graspdata.hands import get_hand
from graspdata.hands.reach import hand_reach_m


@pytest.mark.parametrize("name", ["dlr_hit_2", "shadow"])
def test_no_pose_of_the_hand_reaches_farther_than_its_reach(name):
    hand = get_hand(name)
    model = mujoco.MjModel.from_xml_path(str(hand.mjcf_path))
    data = mujoco.MjData(model)
    root = model.body(hand.root_body).id

    def in_hand(body: int) -> bool:
        while body > 0 and body != root:
            body = int(model.body_parentid[body])
        return body == root

    hand_geoms = [g for g in range(model.ngeom) if in_hand(int(model.geom_bodyid[g]))]
    adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in hand.joint_names]
    lower, upper = hand.joint_limits_rad
    rng = np.random.default_rng(0)
    farthest_m = 0.0
    for theta in [lower, upper, *rng.uniform(lower, upper, (200, len(lower)))]:
        data.qpos[adr] = hand.enforce_coupling(theta)
        mujoco.mj_kinematics(model, data)
        offsets = data.geom_xpos[hand_geoms] - data.xpos[root]
        distances = np.linalg.norm(offsets, axis=1) + model.geom_rbound[hand_geoms]
        farthest_m = max(farthest_m, float(distances.max()))
    reach_m = hand_reach_m(hand)
    assert farthest_m <= reach_m + 1e-9
    assert reach_m < farthest_m + 0.02  # the bound is of the hand's size, not far above it
    assert 0.1 < reach_m < 0.4  # a human-sized hand
