"""Diversity figures: equal-area approach cells, coverage, joint entropy, per object."""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspdata.hands import get_hand
from graspdata.rotations import axis_angle_quat, multiply
from graspdata.sim.diversity import (
    APPROACH_CELLS,
    _cell_centres,
    approach_cells,
    diversity,
    diversity_by_object,
    entropy_joints,
    joint_entropy,
    palm_normals,
)


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    azimuth = np.pi * (1.0 + 5.0**0.5) * i
    r = np.sqrt(1.0 - z**2)
    return np.stack([r * np.cos(azimuth), r * np.sin(azimuth), z], axis=1)


def test_the_20_cells_have_equal_areas():
    counts = np.bincount(approach_cells(_fibonacci_sphere(200_000)), minlength=APPROACH_CELLS)
    assert len(counts) == APPROACH_CELLS
    assert counts / counts.sum() == pytest.approx(np.full(20, 1 / 20), abs=0.001)


def test_coverage_counts_the_cells_that_hold_a_grasp():
    hand = get_hand()
    centres = _cell_centres()
    # wrist rotations whose palm normal points at each cell centre
    axis = np.asarray(hand.approach_axis, dtype=float)
    quats = []
    for target in centres:
        cross = np.cross(axis, target)
        angle = math.atan2(np.linalg.norm(cross), float(axis @ target))
        turn = cross / np.linalg.norm(cross) if np.linalg.norm(cross) > 1e-12 else [1.0, 0, 0]
        quats.append(axis_angle_quat(np.asarray(turn), angle))
    quats = np.asarray(quats)
    assert palm_normals(hand, quats) == pytest.approx(centres, abs=1e-9)
    theta = np.zeros((20, len(hand.joint_names)))
    everywhere = diversity(["large_wrap"] * 20, quats, theta, hand)
    assert everywhere["approach_coverage"] == 1.0
    # spinning the hand about its palm normal changes no cell
    spin = np.asarray([multiply(q, axis_angle_quat(axis, 1.0)) for q in quats[:1]] * 20)
    one_way = diversity(["large_wrap"] * 20, spin, theta, hand)
    assert one_way["approach_coverage"] == 1 / 20
    assert one_way["grasp_types"] == {"large_wrap": 20}


def test_joint_entropy_is_zero_for_one_pose_and_near_ln_100_for_a_uniform_spread():
    lower, upper = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    same = np.tile([0.5, 0.0], (1000, 1))
    assert joint_entropy(same, lower, upper) == [0.0, 0.0]
    spread = np.random.default_rng(0).uniform(lower, upper, size=(100_000, 2))
    assert joint_entropy(spread, lower, upper) == pytest.approx([math.log(100)] * 2, abs=0.01)


def test_figures_per_object_and_overall():
    hand = get_hand()
    n_joints = len(hand.joint_names)
    lower, upper = (np.asarray(v) for v in hand.joint_limits_rad)
    rng = np.random.default_rng(1)
    rows = [
        {
            "object_id": "a" if i < 30 else "b",
            "grasp_type": "large_wrap" if i % 3 else "pen_pinch",
            "wrist_quaternion_wxyz": (rng.normal(size=4) / 2).tolist(),
            "joint_angles": rng.uniform(lower, upper, n_joints).tolist(),
        }
        for i in range(50)
    ]
    for row in rows:
        quat = np.asarray(row["wrist_quaternion_wxyz"])
        row["wrist_quaternion_wxyz"] = (quat / np.linalg.norm(quat)).tolist()
    figures = diversity_by_object(rows, hand)
    assert set(figures["per_object"]) == {"a", "b"}
    assert figures["overall"]["n_grasps"] == 50
    assert figures["per_object"]["a"]["n_grasps"] == 30
    assert sum(figures["overall"]["grasp_types"].values()) == 50
    assert (
        figures["overall"]["approach_coverage"] >= figures["per_object"]["b"]["approach_coverage"]
    )
    assert 0 < figures["overall"]["joint_entropy_nats_mean"] <= math.log(100)


@pytest.mark.parametrize(("hand_name", "independent"), [("dlr_hit_2", 15), ("shadow", 18)])
def test_the_mean_entropy_counts_a_coupled_joint_once(hand_name, independent):
    hand = get_hand(hand_name)
    joints = entropy_joints(hand)
    followers = {hand.joint_index(c.follower) for c in hand.couplings}
    assert len(joints) == independent and not followers & set(joints)
    coupling = hand.couplings[0]
    leader = hand.joint_index(coupling.leader)
    lower, upper = (np.asarray(v) for v in hand.joint_limits_rad)
    theta = np.tile((lower + upper) / 2, (20_000, 1))
    theta[:, leader] = np.random.default_rng(3).uniform(lower[leader], upper[leader], 20_000)
    theta = np.stack([hand.enforce_coupling(row) for row in theta])  # the follower moves too
    per_joint = joint_entropy(theta, lower, upper)
    assert per_joint[hand.joint_index(coupling.follower)] > 4  # it repeats its leader's spread
    quaternions = np.tile([1.0, 0.0, 0.0, 0.0], (len(theta), 1))
    figures = diversity(["large_wrap"] * len(theta), quaternions, theta, hand)
    assert figures["joint_entropy_nats_mean"] == pytest.approx(per_joint[leader] / independent)


def test_without_a_grasp_the_entropy_is_undefined_not_zero():
    hand = get_hand("dlr_hit_2")
    figures = diversity([], np.empty((0, 4)), np.empty((0, len(hand.joint_names))), hand)
    assert figures["n_grasps"] == 0 and figures["joint_entropy_nats_mean"] is None
