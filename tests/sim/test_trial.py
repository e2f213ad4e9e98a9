"""Physics tests of the validation trial: each fails if the physics or the protocol is wrong."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspdata.hands import get_hand
from graspdata.sim import FailureReason, SimParams, TrialInput, build_scene, run_trial
from graspdata.sim.trial import approach_pose, hold_test
from tests.sim.scenes import box_spec, can_mesh, can_spec, mesh_spec, open_hand, wrap_candidate

DROPPED = {FailureReason.DROPPED_UNDER_GRAVITY, FailureReason.DROPPED_WHILE_SHAKING}


@pytest.fixture(scope="module")
def hand():
    return get_hand()


@pytest.fixture(scope="module")
def params():
    return SimParams()


@pytest.fixture(scope="module")
def light_can(hand, params):
    return build_scene(hand, can_spec(mass_kg=0.2), params)


@pytest.fixture(scope="module")
def wrap_result(hand, light_can):
    return run_trial(light_can, wrap_candidate(hand))


def test_wrap_grasp_around_a_light_can_succeeds(wrap_result, params):
    result = wrap_result
    assert result.success and result.failure_reason is None
    assert result.contacts_per_part["thumb"] >= 1
    assert sum(n > 0 for n in result.contacts_per_part.values()) >= 3
    for phase in ("gravity", "shake"):
        assert result.drift_m[phase] < params.drop_translation_m
        assert result.drift_rad[phase] < params.drop_rotation_rad
    assert result.settled_theta_rad is not None and len(result.settled_theta_rad) == 20


@pytest.mark.parametrize(
    "light_object",
    [lambda: mesh_spec(can_mesh(), mass_kg=0.3), lambda: box_spec(mass_kg=0.2)],
    ids=["mesh_can_0.3kg", "box_0.2kg"],
)
def test_wrap_grasp_around_other_light_objects_succeeds(hand, params, light_object):
    assert run_trial(build_scene(hand, light_object(), params), wrap_candidate(hand)).success


def test_the_same_grasp_with_open_fingers_fails(hand, light_can):
    result = run_trial(light_can, wrap_candidate(hand, target_theta=open_hand(hand)))
    assert not result.success
    assert result.failure_reason in DROPPED | {FailureReason.NO_CONTACT}


@pytest.mark.parametrize("heavy_object", [can_spec, box_spec], ids=["can", "box"])
def test_the_same_grasp_around_a_5_kg_object_fails(hand, params, heavy_object):
    scene = build_scene(hand, heavy_object(mass_kg=5.0), params)
    result = run_trial(scene, wrap_candidate(hand))
    assert not result.success and result.failure_reason in DROPPED
    assert result.settled_theta_rad is not None  # it closed, then gravity won


@pytest.mark.parametrize("mass_kg", [0.6, 0.8, 1.0, 1.2, 1.6])
def test_the_label_is_the_label_of_a_3_s_hold(hand, params, mass_kg):
    """Slow slip: a can that creeps out of the hand within 3 s must not be a success.

    Under the earlier gravity phase (soft friction, 0.3 s at most) the 0.6-1.0 kg cans
    passed and then slid out 1-3 s later.
    """
    held_3_s = dataclasses.replace(params, gravity_min_s=3.0, gravity_max_s=3.0)
    trial = run_trial(build_scene(hand, can_spec(mass_kg=mass_kg), params), wrap_candidate(hand))
    long = run_trial(build_scene(hand, can_spec(mass_kg=mass_kg), held_3_s), wrap_candidate(hand))
    assert trial.success == long.success


def test_the_gravity_phase_ends_once_the_object_is_slower_than_its_threshold(
    hand, params, wrap_result
):
    """The 0.2 kg can settles slowly (2.4 mm/s after 1.4 s): held the whole 1.5 s by default;
    with a 5 cm/s threshold its phase ends once the fingers stop too (0.2 rad/s, ~0.8 s)."""
    lax = dataclasses.replace(params, gravity_stable_speed_mps=0.05)
    quick = run_trial(build_scene(hand, can_spec(mass_kg=0.2), lax), wrap_candidate(hand))
    assert quick.success and wrap_result.success
    assert wrap_result.steps - quick.steps >= params.steps(0.5)


def _settled(result, candidate):
    return TrialInput(
        result.settled_wrist_pos_m,
        result.settled_wrist_quat_wxyz,
        result.settled_theta_rad,
        candidate.target_theta_rad,
        candidate.seed,
    )


def test_a_held_grasp_holds_with_the_hand_fixed_palm_down_and_up(hand, params, light_can):
    candidate = wrap_candidate(hand)
    grasp = _settled(run_trial(light_can, candidate), candidate)
    for palm_up in (False, True):
        held = hold_test(light_can, grasp, palm_up, duration_s=1.0)
        assert held.held and held.drift_m < params.drop_translation_m
        assert held.steps == params.steps(params.settle_min_s) + params.steps(1.0)


def test_a_5_kg_can_falls_out_of_the_fixed_hand_either_way(hand, params):
    scene = build_scene(hand, can_spec(mass_kg=5.0), params)
    candidate = wrap_candidate(hand)
    grasp = _settled(run_trial(scene, candidate), candidate)
    for palm_up in (False, True):
        dropped = hold_test(scene, grasp, palm_up, duration_s=1.0)
        assert not dropped.held and dropped.steps < params.steps(params.settle_min_s + 1.0)


def test_palm_up_an_open_hand_carries_a_box_that_palm_down_drops(hand, params):
    """Only gravity's direction differs: palm down the box falls away, palm up it rests."""
    scene = build_scene(hand, box_spec(mass_kg=0.2), params)
    candidate = wrap_candidate(hand, target_theta=open_hand(hand))
    grasp = _settled(run_trial(scene, candidate), candidate)
    palm_down, palm_up = (hold_test(scene, grasp, up, duration_s=1.0) for up in (False, True))
    assert not palm_down.held and palm_down.drift_m > params.drop_translation_m
    assert palm_up.held


def test_a_pregrasp_inside_the_object_is_rejected(hand, light_can):
    inside = dataclasses.replace(wrap_candidate(hand), wrist_pos_m=(0.0, 0.0, 0.0))
    result = run_trial(light_can, inside)
    assert result.failure_reason is FailureReason.PREGRASP_COLLISION
    assert result.steps == 0 and result.settled_theta_rad is None


def test_j3_follows_j2_within_a_milliradian_while_grasping(hand, wrap_result):
    assert wrap_result.max_coupling_error_rad <= 1e-3
    theta = np.asarray(wrap_result.settled_theta_rad)
    for coupling in hand.couplings:
        follower, leader = hand.joint_index(coupling.follower), hand.joint_index(coupling.leader)
        assert abs(theta[follower] - theta[leader]) <= 1e-3
    assert theta[hand.joint_index("index_j2")] > 0.2  # the fingers did close


def test_same_inputs_give_a_bit_identical_outcome(hand, params, light_can, wrap_result):
    data = mujoco.MjData(light_can.model)
    run_trial(light_can, wrap_candidate(hand, palm_distance_m=0.07), data)  # dirty the data
    assert run_trial(light_can, wrap_candidate(hand), data) == wrap_result
    fresh_scene = build_scene(hand, can_spec(mass_kg=0.2), params)
    assert run_trial(fresh_scene, wrap_candidate(hand)) == wrap_result


def test_the_seed_only_changes_the_shake(hand, light_can, wrap_result):
    other = run_trial(light_can, wrap_candidate(hand, seed=7))
    assert other.settled_wrist_pos_m == wrap_result.settled_wrist_pos_m
    assert other.settled_theta_rad == wrap_result.settled_theta_rad
    assert other.drift_m["gravity"] == wrap_result.drift_m["gravity"]
    assert other.drift_m["shake"] != wrap_result.drift_m["shake"]


def _depth_at(scene, candidate, hand, distance_m: float) -> float:
    """Deepest hand-object penetration with the pre-grasp moved ``distance_m`` along the
    approach axis: an independent kinematic check in the object frame.
    """
    approach = Rotation.from_quat(candidate.wrist_quat_wxyz, scalar_first=True).apply(
        hand.approach_axis
    )
    data = mujoco.MjData(scene.model)
    adr = scene.root_qpos_adr
    data.qpos[adr : adr + 3] = np.asarray(candidate.wrist_pos_m) + distance_m * approach
    data.qpos[adr + 3 : adr + 7] = candidate.wrist_quat_wxyz
    data.qpos[scene.joint_qpos_adr] = candidate.pregrasp_theta_rad
    mujoco.mj_fwdPosition(scene.model, data)
    return max([0.0] + [-data.contact[i].dist for i in range(data.ncon)])


def test_the_approach_stops_just_short_of_first_contact(hand, params, light_can, wrap_result):
    candidate = wrap_candidate(hand)
    stop_m = wrap_result.approach_distance_m
    assert 0.0 < stop_m < params.approach_distance_m
    assert _depth_at(light_can, candidate, hand, stop_m) == 0.0
    beyond_m = stop_m + params.approach_clearance_m + 2 * params.sweep_resolution_m
    assert _depth_at(light_can, candidate, hand, beyond_m) > 0.0


def test_approach_pose_is_where_the_trial_starts_closing(hand, light_can, wrap_result):
    candidate = wrap_candidate(hand)
    data = mujoco.MjData(light_can.model)
    pose = approach_pose(light_can, candidate, data)
    assert pose is not None
    # the pose in the object frame: the pre-grasp moved along its palm normal by the approach
    rotation = Rotation.from_quat(pose.object_quat_wxyz, scalar_first=True).inv()
    in_object = rotation.apply(pose.wrist_pos_m)
    moved_m = np.linalg.norm(in_object - np.asarray(candidate.wrist_pos_m))
    assert moved_m == pytest.approx(wrap_result.approach_distance_m, abs=1e-9)
    np.testing.assert_array_equal(
        pose.target_theta_rad, hand.enforce_coupling(pose.target_theta_rad)
    )
    inside = dataclasses.replace(candidate, wrist_pos_m=(0.0, 0.0, 0.0))
    assert approach_pose(light_can, inside, data) is None


def test_a_pregrasp_touching_within_tolerance_is_simulated(hand, params, light_can, wrap_result):
    candidate = wrap_candidate(hand)
    start_m = wrap_result.approach_distance_m + params.approach_clearance_m
    distances_m = start_m + 0.0001 * np.arange(50)
    depths_m = [_depth_at(light_can, candidate, hand, d) for d in distances_m]
    distance_m = next(d for d, depth in zip(distances_m, depths_m, strict=True) if depth > 0.0001)
    assert _depth_at(light_can, candidate, hand, distance_m) < params.pregrasp_tolerance_m
    approach = Rotation.from_quat(candidate.wrist_quat_wxyz, scalar_first=True).apply(
        hand.approach_axis
    )
    touching = dataclasses.replace(
        candidate, wrist_pos_m=tuple(np.asarray(candidate.wrist_pos_m) + distance_m * approach)
    )
    result = run_trial(light_can, touching)
    assert result.failure_reason is not FailureReason.PREGRASP_COLLISION
    assert result.approach_distance_m == 0.0 and result.steps > 0


def test_the_settled_grasp_is_recorded_in_the_object_frame(light_can, wrap_result):
    # Re-posing the hand at the recorded grasp around the object at the origin touches it.
    data = mujoco.MjData(light_can.model)
    adr = light_can.root_qpos_adr
    data.qpos[adr : adr + 3] = wrap_result.settled_wrist_pos_m
    data.qpos[adr + 3 : adr + 7] = wrap_result.settled_wrist_quat_wxyz
    data.qpos[light_can.joint_qpos_adr] = wrap_result.settled_theta_rad
    mujoco.mj_fwdPosition(light_can.model, data)
    depths = [-data.contact[i].dist for i in range(data.ncon)]
    assert data.ncon >= 3 and max(depths) < 0.002


def test_a_blown_up_simulation_is_reported_not_raised(hand):
    stiff = SimParams(timestep_s=0.01, contact_solref=(-1e9, -1.0))
    scene = build_scene(hand, can_spec(mass_kg=0.2), stiff)
    result = run_trial(scene, wrap_candidate(hand))
    assert result.failure_reason is FailureReason.SIM_UNSTABLE and not result.success


def test_malformed_candidates_are_rejected(hand):
    good = wrap_candidate(hand)
    with pytest.raises(ValueError, match="unit quaternion"):
        dataclasses.replace(good, wrist_quat_wxyz=(1.0, 1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        dataclasses.replace(good, wrist_pos_m=(np.nan, 0.0, 0.0))
    short = TrialInput(good.wrist_pos_m, good.wrist_quat_wxyz, (0.0,) * 19, (0.0,) * 19, 0)
    scene = build_scene(hand, can_spec(), SimParams())
    with pytest.raises(ValueError, match="20 entries"):
        run_trial(scene, short)


def test_the_outcome_does_not_depend_on_the_object_frame(hand, params, wrap_result):
    # The same can and grasp, described in an object frame turned by `turn`: the trial
    # orients gravity by the grasp, so the physics (and the label) must not change.
    turn = Rotation.from_euler("xyz", (90, 30, -60), degrees=True)
    spec = can_spec(mass_kg=0.2)
    spec.geom("can").quat = turn.inv().as_quat(scalar_first=True)
    candidate = wrap_candidate(hand)
    wrist_rot = turn.inv() * Rotation.from_quat(candidate.wrist_quat_wxyz, scalar_first=True)
    turned = dataclasses.replace(
        candidate,
        wrist_pos_m=tuple(turn.inv().apply(candidate.wrist_pos_m)),
        wrist_quat_wxyz=tuple(wrist_rot.as_quat(scalar_first=True)),
    )
    result = run_trial(build_scene(hand, spec, params), turned)
    assert result.failure_reason == wrap_result.failure_reason
    expected_pos = turn.inv().apply(wrap_result.settled_wrist_pos_m)
    np.testing.assert_allclose(result.settled_wrist_pos_m, expected_pos, atol=1e-4)
    np.testing.assert_allclose(result.settled_theta_rad, wrap_result.settled_theta_rad, atol=1e-3)
    for phase in ("gravity", "shake"):  # gravity acts the same way relative to the hand
        assert result.drift_m[phase] == pytest.approx(wrap_result.drift_m[phase], abs=2e-4)
        assert result.drift_rad[phase] == pytest.approx(wrap_result.drift_rad[phase], abs=2e-3)


def test_the_one_call_closing_ramp_equals_single_steps(hand, light_can, wrap_result, monkeypatch):
    """The rollout of the closing ramp is bit-identical to stepping it in Python."""
    from graspdata.sim import trial as trial_module

    def single_steps(self, ctrl):
        return self._advance(len(ctrl), self._no_check, ctrl=ctrl)

    monkeypatch.setattr(trial_module._Trial, "_open_loop", single_steps)
    assert run_trial(light_can, wrap_candidate(hand)) == wrap_result
    opened = run_trial(light_can, wrap_candidate(hand, palm_distance_m=0.07))
    monkeypatch.undo()
    assert run_trial(light_can, wrap_candidate(hand, palm_distance_m=0.07)) == opened
