"""The validation trial of one grasp candidate (seed paper 000's four steps).

1. The object floats free but weightless (a weld that is later released flings it);
   the hand starts at the pre-grasp, approaches along its palm normal until just
   before first contact (a collision-checked kinematic sweep), closes to the
   target θ and settles.
2. Gravity acts on the object; the position servos keep squeezing. The scene is
   oriented so gravity pulls the object away from the palm (palm down): the
   hardest hand orientation, and one that does not depend on the arbitrary
   orientation of the object's mesh frame.
3. The wrist is shaken along the three hand axes at once (one frequency per axis,
   cosine ramps); the grasp must keep the object within the drop thresholds of its
   pose in the hand at the end of step 1.
4. Metrics: outcome, drift per phase, contacts per finger, settled grasp.

Controls are precomputed per trial; the physics runs in ``mj_step`` chunks between
checks every ``check_every_steps`` steps, where failures end the trial early. The
closing ramp, which has per-step targets and no early exit, runs in one
``mujoco.rollout`` call (bit-identical to single steps, without Python per step).
Numerical blow-ups are reported as ``sim_unstable``, never raised.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum, StrEnum

import mujoco
import mujoco.rollout
import numpy as np

from graspdata.rotations import axis_angle_quat, inverse, multiply, rotate
from graspdata.sim.scene import Scene

_UNSTABLE_WARNINGS = np.array(
    [
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADCTRL,
        mujoco.mjtWarning.mjWARN_CONTACTFULL,
        mujoco.mjtWarning.mjWARN_CNSTRFULL,
    ],
    dtype=np.intp,
)
_WORLD_DOWN = np.array([0.0, 0.0, -1.0])
# What an open-loop ``rollout`` call takes per step: everything ``_reset`` and the
# phases set besides the state (targets, wrist mocap, the closing phase's weight relief).
OPEN_LOOP_CONTROL = (
    mujoco.mjtState.mjSTATE_CTRL
    | mujoco.mjtState.mjSTATE_MOCAP_POS
    | mujoco.mjtState.mjSTATE_MOCAP_QUAT
    | mujoco.mjtState.mjSTATE_XFRC_APPLIED
)
_FULL_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


class FailureReason(StrEnum):
    PREGRASP_COLLISION = "pregrasp_collision"
    NO_CONTACT = "no_contact"
    DROPPED_UNDER_GRAVITY = "dropped_under_gravity"
    DROPPED_WHILE_SHAKING = "dropped_while_shaking"
    SIM_UNSTABLE = "sim_unstable"


class Phase(StrEnum):
    CLOSE = "close"
    GRAVITY = "gravity"
    SHAKE = "shake"


@dataclass(frozen=True)
class TrialInput:
    """What a sampler proposes: pre-grasp wrist pose in the object frame, θ before and after.

    ``seed`` makes the trial's only random choice (the shake's phase per axis).
    """

    wrist_pos_m: tuple[float, float, float]
    wrist_quat_wxyz: tuple[float, float, float, float]
    pregrasp_theta_rad: tuple[float, ...]
    target_theta_rad: tuple[float, ...]
    seed: int

    def __post_init__(self) -> None:
        pos, quat = np.asarray(self.wrist_pos_m, float), np.asarray(self.wrist_quat_wxyz, float)
        if pos.shape != (3,) or quat.shape != (4,):
            raise ValueError("a grasp candidate needs a 3-vector position and a w-x-y-z quaternion")
        values = np.concatenate([pos, quat, self.pregrasp_theta_rad, self.target_theta_rad])
        if not np.isfinite(values).all():
            raise ValueError("a grasp candidate must be finite")
        if abs(np.linalg.norm(quat) - 1.0) > 1e-5:  # float32 records round to ~1e-7
            raise ValueError("wrist_quat_wxyz must be a unit quaternion")


@dataclass(frozen=True)
class TrialResult:
    """Outcome of one trial; poses are in the object frame.

    The settled grasp (wrist pose and θ at the end of step 1) is the grasp to
    record; it is None only when the trial stopped before step 1 ended. Drift is the
    object's motion per phase: in the world during closing (how far the fingers
    shoved it), relative to the hand afterwards (measured from the settled grasp).
    """

    success: bool
    failure_reason: FailureReason | None
    settled_wrist_pos_m: tuple[float, float, float] | None
    settled_wrist_quat_wxyz: tuple[float, float, float, float] | None
    settled_theta_rad: tuple[float, ...] | None
    approach_distance_m: float
    drift_m: dict[str, float]
    drift_rad: dict[str, float]
    contacts_per_part: dict[str, int]
    max_coupling_error_rad: float
    steps: int


def simulation_unstable(data: mujoco.MjData) -> bool:
    """A MuJoCo instability warning (it counts auto-resets too) or a non-finite acceleration."""
    if data.warning.number[_UNSTABLE_WARNINGS].any():
        return True
    return not np.isfinite(data.qacc).all()


def free_path_distance_m(
    touches_at: Callable[[float], bool], max_distance_m: float, step_m: float, resolution_m: float
) -> float:
    """The longest contact-free distance along a straight path, up to ``max_distance_m``.

    ``touches_at(d)`` tells whether the moving body touches anything at distance ``d``
    (0 is free). A sweep in ``step_m`` steps finds the first touching distance, which
    bisection refines to ``resolution_m``; ``max_distance_m`` comes back when the whole
    path is free. Shared by every protocol that approaches an object kinematically.
    """
    free_m, blocked_m = 0.0, None
    for distance_m in np.arange(step_m, max_distance_m, step_m):
        if touches_at(distance_m):
            blocked_m = distance_m
            break
        free_m = distance_m
    if blocked_m is None:
        if not touches_at(max_distance_m):
            return max_distance_m
        blocked_m = max_distance_m
    while blocked_m - free_m > resolution_m:
        middle_m = 0.5 * (free_m + blocked_m)
        if touches_at(middle_m):
            blocked_m = middle_m
        else:
            free_m = middle_m
    return free_m


class _Check(Enum):
    CONTINUE = 0
    DONE = 1
    FAILED = 2
    UNSTABLE = 3


def run_trial(
    scene: Scene, candidate: TrialInput, data: mujoco.MjData | None = None
) -> TrialResult:
    """Simulate ``candidate`` in ``scene``; ``data`` (reset here) may be reused across trials."""
    return _Trial(scene, candidate, data if data is not None else mujoco.MjData(scene.model)).run()


@dataclass(frozen=True)
class HoldResult:
    """A settled grasp held with the hand fixed: did the object stay, and how far it drifted."""

    held: bool
    drift_m: float
    drift_rad: float
    steps: int


def hold_test(
    scene: Scene,
    grasp: TrialInput,
    gravity_toward_palm: bool,
    duration_s: float = 1.0,
    data: mujoco.MjData | None = None,
) -> HoldResult:
    """Re-simulate a settled grasp from rest, the hand fixed, under gravity for ``duration_s``.

    ``grasp`` is the settled wrist pose and θ (as ``pregrasp_theta_rad``) with the closing
    target the servos squeeze towards (``target_theta_rad``). Gravity pulls the object
    away from the palm (``gravity_toward_palm`` False: palm down, the trial's own
    orientation) or into it (True: palm up). After ``settle_min_s`` held weightless, the
    object must stay within the trial's drop thresholds of its pose in the hand; the
    check runs every ``check_every_steps`` and a drop ends the test. An independent
    check of the labels: no approach, no closing ramp, no shake.
    """
    trial = _Trial(scene, grasp, data if data is not None else mujoco.MjData(scene.model))
    if gravity_toward_palm:
        trial.turn_palm_up()
    return trial.hold(duration_s)


@dataclass(frozen=True)
class ApproachPose:
    """Where a trial's closing starts: the world poses after the approach sweep.

    The object sits at the origin with ``object_quat_wxyz``; θ values are validated
    (clipped, coupled). For studies of the protocol that need the trial's own start.
    """

    wrist_pos_m: np.ndarray
    wrist_quat_wxyz: np.ndarray
    object_quat_wxyz: np.ndarray
    pregrasp_theta_rad: np.ndarray
    target_theta_rad: np.ndarray


def approach_pose(scene: Scene, candidate: TrialInput, data: mujoco.MjData) -> ApproachPose | None:
    """The trial's pose at the end of its approach sweep; None when the pre-grasp collides."""
    trial = _Trial(scene, candidate, data)
    trial._reset()
    if trial._deepest_penetration_m() > scene.params.pregrasp_tolerance_m:
        return None
    approach_m = trial._free_approach_distance()
    return ApproachPose(
        wrist_pos_m=trial.wrist_start_pos + approach_m * trial._wrist_axis(0),
        wrist_quat_wxyz=trial.wrist_quat,
        object_quat_wxyz=trial.world_from_object,
        pregrasp_theta_rad=_valid_theta(scene, candidate.pregrasp_theta_rad),
        target_theta_rad=_valid_theta(scene, candidate.target_theta_rad),
    )


def pregrasp_penetration(
    scene: Scene, candidate: TrialInput, data: mujoco.MjData
) -> tuple[float, set[str]]:
    """The trial's own pre-grasp test: deepest hand-object penetration (m) at the start
    pose and the contact parts (fingers, palm) that touch the object there."""
    trial = _Trial(scene, candidate, data)
    trial._reset()
    geoms, distances = trial._hand_object_contacts()
    touching = {scene.contact_parts[p] for p in scene.geom_part[geoms[distances < 0.0]]}
    return trial._deepest_penetration_m(), touching


class _Trial:
    """State of one running trial; every method is one protocol step or check."""

    def __init__(self, scene: Scene, candidate: TrialInput, data: mujoco.MjData) -> None:
        self.scene = scene
        self.params = scene.params
        self.model = scene.model
        self.data = data
        self.candidate = candidate
        self.steps = 0
        self.max_coupling_error = 0.0
        self.drift_m: dict[str, float] = {}
        self.drift_rad: dict[str, float] = {}
        hand = scene.hand
        self.pregrasp_ctrl = hand.full_to_actuated(
            _valid_theta(scene, candidate.pregrasp_theta_rad)
        )
        self.target_ctrl = hand.full_to_actuated(_valid_theta(scene, candidate.target_theta_rad))
        quat_in_object = np.asarray(candidate.wrist_quat_wxyz, dtype=float)
        quat_in_object /= np.linalg.norm(quat_in_object)
        self.world_from_object = _palm_down_rotation(scene, quat_in_object)
        self.wrist_start_pos = rotate(self.world_from_object, np.asarray(candidate.wrist_pos_m))
        self.wrist_quat = multiply(self.world_from_object, quat_in_object, normalize=True)
        self.object_start_pose: tuple[np.ndarray, np.ndarray] | None = None
        self.reference_pose: tuple[np.ndarray, np.ndarray] | None = None

    # --- the protocol -----------------------------------------------------------
    def run(self) -> TrialResult:
        self._reset()
        if self._deepest_penetration_m() > self.params.pregrasp_tolerance_m:
            return self._result(FailureReason.PREGRASP_COLLISION, approach_m=0.0, settled=None)
        approach_m = self._free_approach_distance()
        wrist_grasp_pos = self.wrist_start_pos + approach_m * self._wrist_axis(0)
        if not self._close(wrist_grasp_pos):
            return self._result(FailureReason.SIM_UNSTABLE, approach_m, settled=None)
        settled = self._settled_grasp()
        self.drift_m[Phase.CLOSE], self.drift_rad[Phase.CLOSE] = self._object_world_motion()
        contacts = self._contacts_per_part()
        if not any(contacts.values()) and not self._touched_while_closing():
            return self._result(FailureReason.NO_CONTACT, approach_m, settled, contacts)
        self.reference_pose = self._object_in_hand()
        gravity = self._hold_under_gravity()
        if gravity is not _Check.DONE:
            reason = _failure(gravity, FailureReason.DROPPED_UNDER_GRAVITY)
            return self._result(reason, approach_m, settled, contacts)
        shake = self._shake(wrist_grasp_pos)
        if shake is not _Check.DONE:
            reason = _failure(shake, FailureReason.DROPPED_WHILE_SHAKING)
            return self._result(reason, approach_m, settled, contacts)
        return self._result(None, approach_m, settled, contacts)

    def turn_palm_up(self) -> None:
        """Turn the scene half over about a horizontal axis: gravity pushes into the palm."""
        flip = axis_angle_quat(np.array([1.0, 0.0, 0.0]), np.pi)
        self.world_from_object = multiply(flip, self.world_from_object, normalize=True)
        self.wrist_start_pos = rotate(flip, self.wrist_start_pos)
        self.wrist_quat = multiply(flip, self.wrist_quat, normalize=True)

    def hold(self, duration_s: float) -> HoldResult:
        """``hold_test``'s protocol on this trial's grasp (see there)."""
        params, data = self.params, self.data
        self._reset()
        data.ctrl[self.scene.actuator_ids] = self.target_ctrl
        settle = self._advance(params.steps(params.settle_min_s), self._no_check)
        if settle is _Check.UNSTABLE:
            self._set_object_hold(False)  # leave the shared model as it was
            return HoldResult(False, float("nan"), float("nan"), self.steps)
        self.reference_pose = self._object_in_hand()
        self._set_object_hold(False)
        data.xfrc_applied[self.scene.object_body_id, 2] = 0.0
        outcome = self._advance(params.steps(duration_s), self._held)
        drift_m, drift_rad = self._drift_from_reference()
        return HoldResult(outcome is _Check.CONTINUE, drift_m, drift_rad, self.steps)

    def _reset(self) -> None:
        scene, data = self.scene, self.data
        mujoco.mj_resetData(self.model, data)
        theta = _valid_theta(scene, self.candidate.pregrasp_theta_rad)
        data.qpos[scene.joint_qpos_adr] = theta
        self._set_wrist_qpos(self.wrist_start_pos)
        data.mocap_pos[scene.mocap_id] = self.wrist_start_pos
        data.mocap_quat[scene.mocap_id] = self.wrist_quat
        object_adr = scene.object_qpos_adr
        data.qpos[object_adr : object_adr + 3] = 0.0
        data.qpos[object_adr + 3 : object_adr + 7] = self.world_from_object
        data.ctrl[scene.actuator_ids] = self.pregrasp_ctrl
        # Step 1 holds the object in place: weightless (gravity cancelled at its centre of
        # mass) and strongly damped, so closing fingers cannot shove it away, yet it can
        # settle into the grasp's equilibrium. Damping stores no energy, so releasing the
        # hold (unlike a weld) flings nothing.
        data.xfrc_applied[scene.object_body_id, 2] = scene.object_mass_kg * self.params.gravity_mps2
        self._set_object_hold(True)
        mujoco.mj_forward(self.model, data)

    def _free_approach_distance(self) -> float:
        """How far the wrist may travel along the palm normal, stopping short of first contact."""
        params = self.params
        direction = self._wrist_axis(0)
        free_m = free_path_distance_m(
            lambda distance_m: self._touches_at(direction, distance_m),
            params.approach_distance_m,
            params.sweep_step_m,
            params.sweep_resolution_m,
        )
        if free_m >= params.approach_distance_m:
            return params.approach_distance_m
        return max(0.0, free_m - params.approach_clearance_m)

    def _touches_at(self, direction: np.ndarray, distance_m: float) -> bool:
        self._set_wrist_qpos(self.wrist_start_pos + distance_m * direction)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        return bool(self._hand_object_contacts()[0].size)

    def _close(self, wrist_grasp_pos: np.ndarray) -> bool:
        """Step 1 in physics: close and settle. False when the simulation blew up.

        The approach itself is not simulated: the sweep proved the path free of
        contact, so the hand starts at its end, at rest.
        """
        params, data = self.params, self.data
        self._set_wrist_qpos(wrist_grasp_pos)
        data.mocap_pos[self.scene.mocap_id] = wrist_grasp_pos
        mujoco.mj_forward(self.model, data)
        self.object_start_pose = self._object_world_pose()
        ramp = cosine_ramp(params.steps(params.close_duration_s))
        closing = self.pregrasp_ctrl + np.outer(ramp, self.target_ctrl - self.pregrasp_ctrl)
        if self._open_loop(closing) is _Check.UNSTABLE:
            return False
        min_steps = params.steps(params.settle_min_s)
        settle = self._advance(params.steps(params.settle_max_s), self._settled_after(min_steps))
        return settle is not _Check.UNSTABLE

    def _set_object_hold(self, held: bool) -> None:
        """Damp the object's free joint (implicitly integrated, so stable at any value)."""
        adr = self.scene.object_dof_adr
        damping = self.model.dof_damping
        damping[adr : adr + 3] = self.params.hold_damping_n_s_per_m if held else 0.0
        damping[adr + 3 : adr + 6] = self.params.hold_damping_n_m_s_per_rad if held else 0.0

    def _hold_under_gravity(self) -> _Check:
        params = self.params
        self._set_object_hold(False)
        self.data.xfrc_applied[self.scene.object_body_id, 2] = 0.0
        min_steps = params.steps(params.gravity_min_s)
        outcome = self._advance(
            params.steps(params.gravity_max_s),
            self._held_and_settled(min_steps, params.gravity_still_speed_mps),
        )
        self._record_drift(Phase.GRAVITY)
        return _Check.DONE if outcome is _Check.CONTINUE else outcome

    def _shake(self, wrist_grasp_pos: np.ndarray) -> _Check:
        offsets = self._shake_offsets()
        outcome = self._advance(len(offsets), self._held, mocap_pos=wrist_grasp_pos + offsets)
        self._record_drift(Phase.SHAKE)
        return _Check.DONE if outcome is _Check.CONTINUE else outcome

    def _shake_offsets(self) -> np.ndarray:
        """Wrist offsets (world, m) per step: a sinusoid per hand axis, equal peak acceleration."""
        params = self.params
        ramp_steps, hold_steps = (
            params.steps(params.shake_ramp_s),
            params.steps(params.shake_hold_s),
        )
        ramp = cosine_ramp(ramp_steps)
        envelope = np.concatenate([ramp, np.ones(hold_steps), 1.0 - ramp])
        time_s = params.timestep_s * np.arange(1, len(envelope) + 1)
        frequencies = np.asarray(params.shake_frequencies_hz)
        amplitudes_m = params.shake_peak_acceleration_mps2 / (2.0 * np.pi * frequencies) ** 2
        phases = np.random.default_rng(self.candidate.seed).uniform(0.0, 2.0 * np.pi, 3)
        waves = np.sin(2.0 * np.pi * np.outer(time_s, frequencies) + phases) * amplitudes_m
        axes = np.stack([self._wrist_axis(k) for k in range(3)])
        return (envelope[:, None] * waves) @ axes

    # --- stepping and checks ------------------------------------------------------
    def _advance(
        self,
        n_steps: int,
        check: Callable[[int], _Check],
        ctrl: np.ndarray | None = None,
        mocap_pos: np.ndarray | None = None,
    ) -> _Check:
        """Run ``n_steps`` steps, checking every ``check_every_steps``; stop unless CONTINUE.

        Steps without per-step controls run as one ``mj_step`` call per chunk.
        """
        model, data, scene = self.model, self.data, self.scene
        chunk = self.params.check_every_steps
        for start in range(0, n_steps, chunk):
            stop = min(start + chunk, n_steps)
            if ctrl is None and mocap_pos is None:
                mujoco.mj_step(model, data, stop - start)
            else:
                for step in range(start, stop):
                    if ctrl is not None:
                        data.ctrl[scene.actuator_ids] = ctrl[step]
                    if mocap_pos is not None:
                        data.mocap_pos[scene.mocap_id] = mocap_pos[step]
                    mujoco.mj_step(model, data)
            self.steps += stop - start
            if self._unstable():
                return _Check.UNSTABLE
            self._track_coupling()
            outcome = check(stop)
            if outcome is not _Check.CONTINUE:
                return outcome
        return _Check.CONTINUE

    def _open_loop(self, ctrl: np.ndarray) -> _Check:
        """Steps with per-step actuator targets ``ctrl`` and no early exit, in one MuJoCo call.

        ``mujoco.rollout`` steps the same ``mj_step`` in C from the full physics state and
        warm start, so the result is bit-identical to a Python loop of single steps, without
        that loop's per-step cost. Stability is checked at the end (a blow-up cannot end
        the trial early here, only mark it), the J3 = J2 coupling at every
        ``check_every_steps`` step as in ``_advance``.
        """
        model, data = self.model, self.data
        initial = np.empty(mujoco.mj_stateSize(model, _FULL_STATE))
        mujoco.mj_getState(model, data, initial, _FULL_STATE)
        inputs = np.empty(mujoco.mj_stateSize(model, OPEN_LOOP_CONTROL))
        mujoco.mj_getState(model, data, inputs, OPEN_LOOP_CONTROL)
        control = np.repeat(inputs[None], len(ctrl), axis=0)
        control[:, self.scene.actuator_ids] = ctrl  # CTRL leads the control vector
        states, _ = mujoco.rollout.rollout(
            model,
            data,
            initial[None],
            control[None],
            control_spec=OPEN_LOOP_CONTROL,
            initial_warmstart=data.qacc_warmstart[None],
        )
        self.steps += len(ctrl)
        chunk = self.params.check_every_steps
        checked = np.unique(np.append(np.arange(chunk, len(ctrl), chunk), len(ctrl))) - 1
        qpos_start = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)  # TIME, then QPOS
        self._track_coupling(states[0, checked, qpos_start : qpos_start + model.nq])
        return _Check.UNSTABLE if self._unstable() else _Check.CONTINUE

    def _unstable(self) -> bool:
        return simulation_unstable(self.data)

    def _track_coupling(self, qpos: np.ndarray | None = None) -> None:
        """Largest J3 - ratio x J2 error so far, over ``data.qpos`` or rows of ``qpos``."""
        pairs = self.scene.coupling_qpos_adr
        if not len(pairs):
            return
        qpos = self.data.qpos if qpos is None else qpos
        followers, leaders = qpos[..., pairs[:, 0]], qpos[..., pairs[:, 1]]
        error = np.abs(followers - self.scene.coupling_ratios * leaders)
        self.max_coupling_error = max(self.max_coupling_error, float(error.max()))

    def _no_check(self, _steps_done: int) -> _Check:
        return _Check.CONTINUE

    def _settled_after(self, min_steps: int) -> Callable[[int], _Check]:
        speed_mps = self.params.stable_speed_mps

        def check(steps_done: int) -> _Check:
            done = steps_done >= min_steps and self._is_still(speed_mps)
            return _Check.DONE if done else _Check.CONTINUE

        return check

    def _held(self, _steps_done: int) -> _Check:
        translation_m, rotation_rad = self._drift_from_reference()
        params = self.params
        if translation_m > params.drop_translation_m or rotation_rad > params.drop_rotation_rad:
            return _Check.FAILED
        return _Check.CONTINUE

    def _held_and_settled(self, min_steps: int, speed_mps: float) -> Callable[[int], _Check]:
        def check(steps_done: int) -> _Check:
            if self._held(steps_done) is _Check.FAILED:
                return _Check.FAILED
            done = steps_done >= min_steps and self._is_still(speed_mps)
            return _Check.DONE if done else _Check.CONTINUE

        return check

    def _is_still(self, speed_mps: float) -> bool:
        """Object slower than ``speed_mps``, and it and the fingers not turning.

        The wrist is not moving in the phases that ask.
        """
        params, qvel, scene = self.params, self.data.qvel, self.scene
        adr = scene.object_dof_adr
        return (
            np.linalg.norm(qvel[adr : adr + 3]) < speed_mps
            and np.linalg.norm(qvel[adr + 3 : adr + 6]) < params.stable_angular_speed_radps
            and np.abs(qvel[scene.joint_dof_adr]).max() < params.stable_joint_speed_radps
        )

    # --- poses and contacts ---------------------------------------------------------
    def _set_wrist_qpos(self, wrist_pos: np.ndarray) -> None:
        adr = self.scene.root_qpos_adr
        self.data.qpos[adr : adr + 3] = wrist_pos
        self.data.qpos[adr + 3 : adr + 7] = self.wrist_quat

    def _wrist_axis(self, index: int) -> np.ndarray:
        """Hand axis ``index`` in the world: 0 approach, 1 reference, 2 approach x reference."""
        hand = self.scene.hand
        approach, reference = np.asarray(hand.approach_axis), np.asarray(hand.reference_axis)
        local = (approach, reference, np.cross(approach, reference))[index]
        return rotate(self.wrist_quat, local)

    def _object_world_pose(self) -> tuple[np.ndarray, np.ndarray]:
        body = self.scene.object_body_id
        return self.data.xpos[body].copy(), self.data.xquat[body].copy()

    def _hand_world_pose(self) -> tuple[np.ndarray, np.ndarray]:
        body = self.scene.root_body_id
        return self.data.xpos[body].copy(), self.data.xquat[body].copy()

    def _object_in_hand(self) -> tuple[np.ndarray, np.ndarray]:
        return _relative_pose(self._hand_world_pose(), self._object_world_pose())

    def _drift_from_reference(self) -> tuple[float, float]:
        return _pose_distance(self.reference_pose, self._object_in_hand())

    def _object_world_motion(self) -> tuple[float, float]:
        return _pose_distance(self.object_start_pose, self._object_world_pose())

    def _record_drift(self, phase: Phase) -> None:
        self.drift_m[phase], self.drift_rad[phase] = self._drift_from_reference()

    def _settled_grasp(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        wrist_pos, wrist_quat = _relative_pose(self._object_world_pose(), self._hand_world_pose())
        return wrist_pos, wrist_quat, self.data.qpos[self.scene.joint_qpos_adr].copy()

    def _hand_object_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(hand geom id, distance m) of every hand-object contact in ``data``."""
        if self.data.ncon == 0:
            return np.empty(0, dtype=np.intp), np.empty(0)
        contacts = self.data.contact
        geoms, distances = contacts.geom, contacts.dist
        parts = self.scene.geom_part[geoms]
        is_object = self.scene.geom_is_object[geoms]
        first_is_hand = (parts[:, 0] >= 0) & is_object[:, 1]
        second_is_hand = (parts[:, 1] >= 0) & is_object[:, 0]
        hand_geoms = np.concatenate([geoms[first_is_hand, 0], geoms[second_is_hand, 1]])
        return hand_geoms, np.concatenate([distances[first_is_hand], distances[second_is_hand]])

    def _deepest_penetration_m(self) -> float:
        _, distances = self._hand_object_contacts()
        return float(max(0.0, -distances.min())) if distances.size else 0.0

    def _touched_while_closing(self) -> bool:
        """Whether closing moved the object: weightless and damped, only a touch can."""
        params = self.params
        return (
            self.drift_m[Phase.CLOSE] >= params.no_contact_drift_m
            or self.drift_rad[Phase.CLOSE] >= params.no_contact_drift_rad
        )

    def _contacts_per_part(self) -> dict[str, int]:
        parts = self.scene.geom_part[self._hand_object_contacts()[0]]
        counts = np.bincount(parts, minlength=len(self.scene.contact_parts))
        return {name: int(n) for name, n in zip(self.scene.contact_parts, counts, strict=True)}

    def _result(
        self,
        failure: FailureReason | None,
        approach_m: float,
        settled: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
        contacts: dict[str, int] | None = None,
    ) -> TrialResult:
        self._set_object_hold(False)  # leave the shared model as it was
        return TrialResult(
            success=failure is None,
            failure_reason=failure,
            settled_wrist_pos_m=None if settled is None else _floats(settled[0]),
            settled_wrist_quat_wxyz=None if settled is None else _floats(settled[1]),
            settled_theta_rad=None if settled is None else _floats(settled[2]),
            approach_distance_m=float(approach_m),
            drift_m={str(k): v for k, v in self.drift_m.items()},
            drift_rad={str(k): v for k, v in self.drift_rad.items()},
            contacts_per_part=contacts or dict.fromkeys(self.scene.contact_parts, 0),
            max_coupling_error_rad=self.max_coupling_error,
            steps=self.steps,
        )


def _failure(check: _Check, dropped: FailureReason) -> FailureReason:
    return FailureReason.SIM_UNSTABLE if check is _Check.UNSTABLE else dropped


def _valid_theta(scene: Scene, theta_rad: tuple[float, ...]) -> np.ndarray:
    hand = scene.hand
    theta = np.asarray(theta_rad, dtype=float)
    if theta.shape != (hand.n_joints,):
        raise ValueError(f"θ must have {hand.n_joints} entries, got {theta.shape}")
    return hand.enforce_coupling(hand.clip_to_limits(theta))


def cosine_ramp(n_steps: int) -> np.ndarray:
    """0 → 1 over ``n_steps`` with zero slope at both ends (value after each step)."""
    return 0.5 - 0.5 * np.cos(np.pi * np.arange(1, n_steps + 1) / n_steps)


def _palm_down_rotation(scene: Scene, wrist_quat_wxyz: np.ndarray) -> np.ndarray:
    """World-from-object rotation (w-x-y-z) that makes the pre-grasp's approach axis point down."""
    approach = rotate(wrist_quat_wxyz, np.asarray(scene.hand.approach_axis))
    axis = np.cross(approach, _WORLD_DOWN)
    sin_angle = np.linalg.norm(axis)
    cos_angle = float(np.dot(approach, _WORLD_DOWN))
    if sin_angle < 1e-9:
        axis, sin_angle = np.array([1.0, 0.0, 0.0]), 0.0
    return axis_angle_quat(
        axis / max(np.linalg.norm(axis), 1e-12), np.arctan2(sin_angle, cos_angle)
    )


def _relative_pose(
    frame: tuple[np.ndarray, np.ndarray], pose: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """``pose`` (world) expressed in ``frame`` (world): frame⁻¹ · pose."""
    frame_pos, frame_quat = frame
    frame_inverse = inverse(frame_quat)
    return rotate(frame_inverse, pose[0] - frame_pos), multiply(
        frame_inverse, pose[1], normalize=True
    )


def _pose_distance(
    a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
) -> tuple[float, float]:
    """(translation m, rotation angle rad) between two poses."""
    translation_m = float(np.linalg.norm(b[0] - a[0]))
    dot = min(1.0, abs(float(np.dot(a[1], b[1]))))
    return translation_m, 2.0 * float(np.arccos(dot))


def _floats(values: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in values)
