"""The DLR/HIT Hand II model against the published facts, and the HandSpec built from it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspdata.hands import available_hands, get_hand

# ../shared/reference/dlr-hit-hand-ii.md, "Finger bases in the hand base frame".
FINGER_BASES = {
    "thumb": ((0.06218, 0.04437, 0.07873), (0.225810, -1.083656, 0.411355)),
    "index": ((-0.00253, 0.03680, 0.10778), (3.054326, -1.570796, 0.0)),
    "middle": ((-0.00370, 0.01000, 0.11778), (-3.141593, -1.570796, 0.0)),
    "ring": ((0.00000, -0.01680, 0.11258), (-3.054326, -1.570796, 0.0)),
    "little": ((0.00097, -0.04340, 0.09358), (-2.967060, -1.570796, 0.0)),
}
FINGERS = ("thumb", "index", "middle", "ring", "little")


@pytest.fixture(scope="module")
def hand():
    return get_hand("dlr_hit_2")


@pytest.fixture(scope="module")
def model(hand):
    return mujoco.MjModel.from_xml_path(str(hand.mjcf_path))


def test_registry_lists_the_hand_and_rejects_unknown_names():
    assert "dlr_hit_2" in available_hands()
    assert get_hand("dlr_hit_2") is get_hand("dlr_hit_2")
    with pytest.raises(KeyError, match="available"):
        get_hand("schunk_svh")


def test_joint_vector_order_and_size(hand, model):
    expected = tuple(f"{f}_j{j}" for f in FINGERS for j in range(4))
    assert hand.joint_names == expected
    assert hand.n_joints == 20 and hand.n_actuated == 15
    hinge_names = tuple(
        model.joint(i).name
        for i in range(model.njnt)
        if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
    )
    assert hinge_names == expected
    assert model.nu == 15
    assert hand.actuated_joint_names == tuple(f"{f}_j{j}" for f in FINGERS for j in range(3))


def test_joint_limits_follow_the_reference(hand):
    lower, upper = hand.joint_limits_rad
    for finger in FINGERS:
        i = hand.joint_index(f"{finger}_j0")
        assert (lower[i], upper[i]) == pytest.approx((-0.2618, 0.2618))
        j1_lower = -0.8 if finger == "thumb" else 0.0  # thumb: documented departure
        assert (lower[i + 1], upper[i + 1]) == pytest.approx((j1_lower, 1.4835))
        for j in (2, 3):
            assert (lower[i + j], upper[i + j]) == pytest.approx((0.0, 1.1345))


def test_force_limits_come_from_the_10_newton_fingertip_force(hand):
    limits = dict(zip(hand.actuated_joint_names, hand.actuator_force_limits_nm, strict=True))
    for finger in FINGERS:
        assert limits[f"{finger}_j1"] == pytest.approx(10.0 * 0.115, rel=0.01)
        assert limits[f"{finger}_j2"] == pytest.approx(10.0 * 0.060, rel=0.01)
        assert limits[f"{finger}_j0"] == pytest.approx(1.0)


def test_j3_is_rigidly_coupled_to_j2(hand, model):
    assert {(c.follower, c.leader, c.ratio) for c in hand.couplings} == {
        (f"{f}_j3", f"{f}_j2", 1.0) for f in FINGERS
    }
    joint_equalities = np.flatnonzero(model.eq_type == mujoco.mjtEq.mjEQ_JOINT)
    assert len(joint_equalities) == 5
    np.testing.assert_array_equal(model.eq_data[joint_equalities, :5], [[0, 1, 0, 0, 0]] * 5)


def test_finger_bases_sit_at_the_published_poses(model):
    for finger, (xyz, rpy) in FINGER_BASES.items():
        body = model.body(f"{finger}_base")
        np.testing.assert_allclose(body.pos, xyz, atol=1e-9)
        expected = Rotation.from_euler("xyz", rpy)  # URDF rpy: fixed-axis x, y, z
        actual = Rotation.from_quat(body.quat, scalar_first=True)
        assert (expected.inv() * actual).magnitude() < 1e-5


def test_phalanx_lengths(hand, model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for finger in FINGERS:
        medial = data.xpos[model.body(f"{finger}_medial").id]
        distal = data.xpos[model.body(f"{finger}_distal").id]
        proximal = data.xpos[model.body(f"{finger}_proximal").id]
        tip = data.site(f"{finger}_tip").xpos
        assert np.linalg.norm(medial - proximal) == pytest.approx(0.055)
        assert np.linalg.norm(distal - medial) == pytest.approx(0.025)
        assert np.linalg.norm(tip - distal) == pytest.approx(0.027)
    assert hand.fingertip_sites == tuple(f"{f}_tip" for f in FINGERS)


def test_masses_follow_the_reference(model):
    assert model.body_subtreemass[model.body("hand_base").id] == pytest.approx(1.5, abs=0.01)
    assert model.body_mass[model.body("hand_base").id] == pytest.approx(1.1485)
    for finger in FINGERS:
        for link, mass in (
            ("base", 0.0176),
            ("proximal", 0.0232),
            ("medial", 0.0158),
            ("distal", 0.0137),
        ):
            assert model.body_mass[model.body(f"{finger}_{link}").id] == pytest.approx(mass)


def test_palm_frame_and_flexion_direction(hand, model):
    rotation = Rotation.from_quat(hand.palm_quat_wxyz, scalar_first=True).as_matrix()
    np.testing.assert_allclose(rotation[:, 2], hand.approach_axis, atol=1e-12)
    np.testing.assert_allclose(rotation[:, 0], hand.reference_axis, atol=1e-12)
    np.testing.assert_allclose(hand.approach_axis, (1.0, 0.0, 0.0), atol=1e-9)  # palm faces +x
    # Positive flexion curls every long finger's tip towards the palm side (+approach).
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    straight = {f: data.site(f"{f}_tip").xpos.copy() for f in FINGERS[1:]}
    for finger in FINGERS[1:]:
        data.joint(f"{finger}_j1").qpos = 0.5
    mujoco.mj_forward(model, data)
    for finger in FINGERS[1:]:
        moved = data.site(f"{finger}_tip").xpos - straight[finger]
        assert np.dot(moved, hand.approach_axis) > 0.03


def test_collision_model_is_primitives_without_self_collision(model):
    hand_geoms = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    assert hand_geoms
    assert {int(model.geom_type[g]) for g in hand_geoms} <= {
        int(mujoco.mjtGeom.mjGEOM_CAPSULE),
        int(mujoco.mjtGeom.mjGEOM_BOX),
    }
    for a in hand_geoms:
        for b in hand_geoms:
            assert not (model.geom_contype[a] & model.geom_conaffinity[b])
    # A default object geom (contype = conaffinity = 1) does collide with the hand.
    assert all(model.geom_contype[g] & 1 for g in hand_geoms)


def test_wrist_is_a_welded_free_body_with_gravity_compensation(hand, model):
    root = model.body(hand.root_body)
    assert model.jnt_type[root.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
    mocap = model.body(hand.wrist_mocap_body)
    assert model.body_mocapid[mocap.id] >= 0
    weld = model.equality(hand.wrist_weld)
    assert weld.type[0] == mujoco.mjtEq.mjEQ_WELD
    assert {int(weld.obj1id[0]), int(weld.obj2id[0])} == {mocap.id, root.id}
    anchor = weld.data[3:6]  # on the hand, near its centre of mass, not at the world origin
    assert np.linalg.norm(anchor - model.body_ipos[root.id]) < 1e-9
    hand_bodies = [b for b in range(model.nbody) if model.body_rootid[b] == root.id]
    assert all(model.body_gravcomp[b] == 1.0 for b in hand_bodies)


def test_theta_helpers(hand):
    q15 = np.linspace(0.1, 1.5, 15)
    theta = hand.actuated_to_full(q15)
    for finger in FINGERS:
        assert theta[hand.joint_index(f"{finger}_j3")] == theta[hand.joint_index(f"{finger}_j2")]
    np.testing.assert_array_equal(hand.full_to_actuated(theta), q15)
    lower, upper = hand.joint_limits_rad
    clipped = hand.clip_to_limits(np.full(20, 5.0))
    np.testing.assert_array_equal(clipped, upper)
    assert np.all(hand.clip_to_limits(np.full(20, -5.0)) == lower)
    with pytest.raises(ValueError):
        hand.actuated_to_full(np.zeros(14))
    assert hand.finger_of_body("ring_medial") == "ring"
    assert hand.finger_of_body("hand_base") == "palm"


def test_model_identity_is_recorded(hand):
    assert hand.version
    assert len(hand.model_sha256) == 64
