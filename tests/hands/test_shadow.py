"""The Shadow Dexterous Hand model: its numbers, couplings, frames and preshape roles."""

from __future__ import annotations

import json
import shutil

import mujoco
import numpy as np
import pytest

from graspdata.hands import available_hands, get_hand
from graspdata.hands.spec import GRASP_ROLES_FILE, load_hand_spec
from graspdata.sampling.grasp_types import GRASP_TYPES

FINGER_PREFIXES = {"first": "ff", "middle": "mf", "ring": "rf", "little": "lf"}


@pytest.fixture(scope="module")
def hand():
    return get_hand("shadow")


@pytest.fixture(scope="module")
def model(hand):
    return mujoco.MjModel.from_xml_path(str(hand.mjcf_path))


def _palm_frame_tips(hand, model, theta):
    """Fingertip positions (m) in the palm frame (x towards the fingers, z the palm normal)."""
    data = mujoco.MjData(model)
    data.qpos[3] = 1.0
    for name, value in zip(hand.joint_names, theta, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    rotation = data.site("palm").xmat.reshape(3, 3)
    origin = data.site("palm").xpos
    return {s: rotation.T @ (data.site(s).xpos - origin) for s in hand.fingertip_sites}


def test_the_registry_has_both_hands():
    assert {"dlr_hit_2", "shadow"} <= set(available_hands())


def test_joints_actuators_and_couplings_follow_the_source_model(hand, model):
    assert hand.n_joints == 22 and hand.n_actuated == 18 and model.nu == 18
    assert hand.joint_names[:5] == ("th_j5", "th_j4", "th_j3", "th_j2", "th_j1")
    assert {(c.follower, c.leader, c.ratio) for c in hand.couplings} == {
        (f"{p}_j1", f"{p}_j2", 1.0) for p in FINGER_PREFIXES.values()
    }
    lower, upper = hand.joint_limits_rad
    limits = dict(zip(hand.joint_names, zip(lower, upper, strict=True), strict=True))
    assert limits["th_j5"] == pytest.approx((-1.047, 1.047))
    assert limits["th_j1"] == pytest.approx((-1.571, 0.0))
    assert limits["lf_j5"] == pytest.approx((0.0, 0.785))
    for prefix in FINGER_PREFIXES.values():
        assert limits[f"{prefix}_j4"] == pytest.approx((-0.349, 0.349))
        assert limits[f"{prefix}_j3"] == pytest.approx((0.0, 1.571))
    forces = dict(zip(hand.actuator_names, hand.actuator_force_limits_nm, strict=True))
    assert forces["th_a5"] == pytest.approx(2.3722) and forces["ff_a2"] == pytest.approx(0.7245)
    assert hand.approach_axis == pytest.approx((0.0, -1.0, 0.0))
    assert hand.reference_axis == pytest.approx((0.0, 0.0, 1.0))


def test_every_hand_body_belongs_to_a_finger_or_the_palm(hand, model):
    root = model.body(hand.root_body).id
    for body_id in range(model.nbody):
        body = model.body(body_id)
        if body_id == root or body.name == hand.wrist_mocap_body or body_id == 0:
            continue
        assert hand.finger_of_body(body.name) != "palm", body.name


def test_flexion_curls_each_finger_towards_the_palm_side(hand, model):
    open_tips = _palm_frame_tips(hand, model, np.zeros(hand.n_joints))
    for finger, prefix in FINGER_PREFIXES.items():
        theta = np.zeros(hand.n_joints)
        for joint in ("j3", "j2"):
            theta[hand.joint_index(f"{prefix}_{joint}")] = 0.8
        curled = _palm_frame_tips(hand, model, hand.enforce_coupling(theta))
        tip = f"{prefix}_tip"
        assert curled[tip][2] > open_tips[tip][2] + 0.03, finger  # out over the palm
        assert curled[tip][0] < open_tips[tip][0] - 0.03, finger  # back towards the wrist


def _family_theta(hand, family, phase):
    roles = hand.require_grasp_roles()
    theta = hand.rest_theta()
    for finger in hand.finger_names:
        preshape = GRASP_TYPES[family].finger_preshape(finger, roles.thumb, roles.fingers)
        ranges = getattr(preshape, phase)
        for role, (low, high) in ranges.items():
            hand.set_role(theta, finger, role, 0.5 * (low + high))
    return hand.enforce_coupling(theta)


@pytest.mark.parametrize("family", sorted(GRASP_TYPES))
def test_closing_a_family_moves_the_thumb_and_fingers_out_over_the_palm(hand, model, family):
    before = _palm_frame_tips(hand, model, _family_theta(hand, family, "pre"))
    after = _palm_frame_tips(hand, model, _family_theta(hand, family, "target"))
    assert after["th_tip"][2] > before["th_tip"][2] + 0.005  # the thumb leaves the palm plane
    assert after["ff_tip"][0] < before["ff_tip"][0] - 0.03  # the first finger curls back


def test_preshape_roles_set_every_actuated_joint_once(hand):
    roles = hand.require_grasp_roles()
    assert roles.thumb == "thumb" and roles.fingers == tuple(FINGER_PREFIXES)
    theta = hand.rest_theta()
    assert theta[hand.joint_index("th_j3")] == pytest.approx(0.0)  # its range's middle


def test_a_roles_file_that_misses_a_joint_is_refused(hand, tmp_path):
    folder = tmp_path / "shadow"
    shutil.copytree(hand.mjcf_path.parent, folder)
    roles = json.loads((folder / GRASP_ROLES_FILE).read_text())
    del roles["rest_fractions"]["lf_j5"]
    (folder / GRASP_ROLES_FILE).write_text(json.dumps(roles))
    with pytest.raises(ValueError, match="each actuated joint once"):
        load_hand_spec(folder)


def test_a_hand_folder_without_roles_loads_but_cannot_be_sampled(hand, tmp_path):
    folder = tmp_path / "shadow"
    shutil.copytree(hand.mjcf_path.parent, folder)
    (folder / GRASP_ROLES_FILE).unlink()
    spec = load_hand_spec(folder)
    assert spec.model_sha256 == hand.model_sha256  # the roles are not part of the model
    with pytest.raises(ValueError, match="cannot be sampled"):
        spec.rest_theta()


def test_a_malformed_roles_file_is_named_in_the_error(hand, tmp_path):
    folder = tmp_path / "shadow"
    shutil.copytree(hand.mjcf_path.parent, folder)
    (folder / GRASP_ROLES_FILE).write_text('{"thumb": "thumb", "joints": {}}')
    with pytest.raises(ValueError, match=f"{GRASP_ROLES_FILE}: not a valid .*fingers: Field req"):
        load_hand_spec(folder)
