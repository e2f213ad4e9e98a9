"""One visual-tactile grasp trial (seed 002's protocol), recorded at the sensor rate.

Unrecorded: the object is put on the table and settles (the hand is parked out of
reach), the grasp is planned from its bounding box plus the seeded position error
(``graspdata.tactile.planning``), the hand is placed at the pre-grasp and the
"before" images I_b are taken. Recorded, at ``sample_rate_hz``:

1. approach: the wrist moves onto the grasp pose (cosine-eased);
2. close: the position targets ramp to the closing preshape;
3. wait: 1 s, the fingers pressing with their force limits;
4. lift: the wrist rises at a constant 20 mm/s; the "during" images I_d are taken as
   the lift ends (the hand at the top, the object in it or left behind);
5. hold.

The object is a free body on a table and is lifted only by the contact forces of the
fingers: it stays in the hand when friction at the taxel-covered pads carries its
weight, and slips or falls otherwise. Nothing is decided early: every trial records
the full sequence, so all arrays of a release have the same length.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import mujoco
import numpy as np

from graspdata.rotations import motion_in_frame
from graspdata.sim.trial import cosine_ramp, simulation_unstable
from graspdata.tactile.cameras import Cameras
from graspdata.tactile.planning import (
    APPROACH_THUMB_FRACTIONS,
    GraspPlan,
    plan_grasp,
    preshape_theta,
    thumb_reach_m,
)
from graspdata.tactile.protocol import TactileProtocol
from graspdata.tactile.scene import TactileScene, collision_points

PARK_HEIGHT_M = 1.0  # where the hand waits while the object settles: far out of reach
_PLACE_GAP_M = 0.0005  # the object is put this far above the table, then settles


class FailureReason(StrEnum):
    NOT_LIFTED = "not_lifted"
    DROPPED_DURING_LIFT = "dropped_during_lift"
    DROPPED_DURING_HOLD = "dropped_during_hold"
    SIM_UNSTABLE = "sim_unstable"


@dataclass(frozen=True)
class TrialSpec:
    """One trial's factors beyond the scene (which fixes object and weight level)."""

    direction: str
    force_level_ma: float
    seed: int


@dataclass(frozen=True, eq=False)
class TrialRecord:
    """Labels and sequences of one trial.

    Sequences have ``T`` samples at ``time_s`` (seconds from the start of the
    approach): ``tactile`` (T, taxels) N, ``joints`` (T, 20) rad, ``actuator_force``
    (T, 15) N·m, ``slip_m`` (T,) the object's displacement relative to the hand from its
    pose at lift start, ``object_rise_m`` (T,) its height above where it settled.
    ``images`` (views, 2, H, W, 3) uint8 and ``depth`` (views, 2, H, W) uint16 mm hold
    I_b then I_d. Times are None when the event did not happen.
    """

    success: bool
    failure_reason: FailureReason | None
    slip_onset_s: float | None
    drop_s: float | None
    grasp_height_m: float
    position_error_m: np.ndarray
    max_slip_m: float
    final_rise_m: float
    taxels_at_lift: int
    time_s: np.ndarray
    tactile: np.ndarray
    joints: np.ndarray
    actuator_force: np.ndarray
    slip_m: np.ndarray
    object_rise_m: np.ndarray
    images: np.ndarray
    depth: np.ndarray
    steps: int


@dataclass(frozen=True)
class Schedule:
    """Per-step wrist targets and servo targets of the recorded phases, and their bounds.

    ``phase_end_steps`` holds the step count at the end of each phase of
    ``TactileProtocol.phase_samples``; every phase lasts a whole number of samples.
    """

    mocap_pos: np.ndarray
    ctrl: np.ndarray
    phase_end_steps: dict[str, int]
    steps_per_sample: int

    @property
    def n_steps(self) -> int:
        return len(self.ctrl)

    @property
    def n_samples(self) -> int:
        return self.n_steps // self.steps_per_sample


def steps_per_sample(protocol: TactileProtocol, timestep_s: float) -> int:
    """Physics steps per sensor sample; the sample period must be whole steps."""
    steps = round(1.0 / (protocol.sample_rate_hz * timestep_s))
    if steps < 1 or abs(steps * timestep_s * protocol.sample_rate_hz - 1.0) > 1e-6:
        raise ValueError(
            f"sample rate {protocol.sample_rate_hz} Hz is not a whole number of "
            f"{timestep_s} s steps"
        )
    return steps


def build_schedule(
    protocol: TactileProtocol,
    timestep_s: float,
    plan: GraspPlan,
    pregrasp_ctrl: np.ndarray,
    target_ctrl: np.ndarray,
) -> Schedule:
    """The recorded phases as per-step arrays (mocap position, servo targets)."""
    per_sample = steps_per_sample(protocol, timestep_s)
    counts = {name: per_sample * n for name, n in protocol.phase_samples().items()}
    grasp, start = plan.grasp_pos_m, plan.pregrasp_pos_m
    approach = start + np.outer(cosine_ramp(counts["approach"]), grasp - start)
    lift_steps = counts["lift"]
    rise = protocol.lift_height_m * np.arange(1, lift_steps + 1) / lift_steps
    lift = grasp + np.outer(rise, [0.0, 0.0, 1.0])
    mocap = np.concatenate(
        [
            approach,
            np.repeat(grasp[None], counts["close"] + counts["wait"], axis=0),
            lift,
            np.repeat(lift[-1][None], counts["hold"], axis=0),
        ]
    )
    closing = pregrasp_ctrl + np.outer(cosine_ramp(counts["close"]), target_ctrl - pregrasp_ctrl)
    after = counts["wait"] + counts["lift"] + counts["hold"]
    ctrl = np.concatenate(
        [
            np.repeat(pregrasp_ctrl[None], counts["approach"], axis=0),
            closing,
            np.repeat(target_ctrl[None], after, axis=0),
        ]
    )
    ends = dict(zip(counts, np.cumsum(list(counts.values())).tolist(), strict=True))
    return Schedule(mocap, ctrl, ends, per_sample)


def trial_error_m(protocol: TactileProtocol, seed: int) -> np.ndarray:
    """The seeded position error: uniform in ±``position_error_m`` per world axis."""
    bound = protocol.position_error_m
    return np.random.default_rng(seed).uniform(-bound, bound, 3)


class TrialRunner:
    """Runs trials in one ``TactileScene``, reusing its ``MjData`` and cameras."""

    def __init__(self, scene: TactileScene, protocol: TactileProtocol, cameras: Cameras) -> None:
        if scene.image_size_px != protocol.image_size_px:
            raise ValueError("the scene was built for another image size than the protocol's")
        self.scene = scene
        self.protocol = protocol
        self.cameras = cameras
        self.data = mujoco.MjData(scene.model)
        self.scratch = mujoco.MjData(scene.model)  # kinematics for planning
        hand = scene.scene.hand
        self.pregrasp_theta = preshape_theta(
            hand, protocol.grasp_type, "pre", APPROACH_THUMB_FRACTIONS
        )
        self.target_theta = preshape_theta(hand, protocol.grasp_type, "target")
        self.force_limits_nm = np.asarray(hand.actuator_force_limits_nm)
        self.thumb_reach_m = thumb_reach_m(scene.scene, self.scratch, self.pregrasp_theta)

    def run(self, trial: TrialSpec) -> TrialRecord:
        """Simulate one trial of ``trial.direction`` at ``trial.force_level_ma``."""
        return _Trial(self, trial).run()


class _Trial:
    def __init__(self, runner: TrialRunner, trial: TrialSpec) -> None:
        self.runner = runner
        self.tscene = runner.scene
        self.scene = runner.scene.scene
        self.model = self.scene.model
        self.data = runner.data
        self.protocol = runner.protocol
        self.trial = trial
        hand = self.scene.hand
        self.pregrasp_ctrl = hand.full_to_actuated(runner.pregrasp_theta)
        self.target_ctrl = hand.full_to_actuated(runner.target_theta)

    def run(self) -> TrialRecord:
        scene, model, data = self.scene, self.model, self.data
        fraction = self.protocol.force_fraction(self.trial.force_level_ma)
        limits = fraction * self.runner.force_limits_nm
        model.actuator_forcerange[scene.actuator_ids] = np.column_stack([-limits, limits])
        settled_z = self._place_and_settle()
        points = collision_points(model, data, scene.object_geom_ids)
        self.runner.scratch.qpos[:] = data.qpos
        plan = plan_grasp(
            scene,
            self.runner.scratch,
            self.tscene.table_geom_id,
            self.protocol,
            self.trial.direction,
            self.runner.thumb_reach_m,
            points.min(axis=0),
            points.max(axis=0),
            trial_error_m(self.protocol, self.trial.seed),
            [self.runner.pregrasp_theta, self.runner.target_theta],
        )
        self._put_hand(plan.pregrasp_pos_m, plan.quat_wxyz)
        before = self.runner.cameras.capture(data)
        schedule = build_schedule(
            self.protocol, model.opt.timestep, plan, self.pregrasp_ctrl, self.target_ctrl
        )
        recording = self._record(schedule, settled_z)
        images = np.stack([before[0], recording.during[0]], axis=1)
        depth = np.stack([before[1], recording.during[1]], axis=1)
        return self._label(plan, schedule, recording, images, depth)

    # --- set-up -----------------------------------------------------------------------
    def _place_and_settle(self) -> float:
        """Put the object on the table centre, the hand far above; settle; return its z."""
        scene, model, data = self.scene, self.model, self.data
        mujoco.mj_resetData(model, data)
        empty = self.tscene.empty
        centre = 0.5 * (empty.bbox_min_m + empty.bbox_max_m)
        adr = scene.object_qpos_adr
        data.qpos[adr : adr + 3] = [-centre[0], -centre[1], -empty.bbox_min_m[2] + _PLACE_GAP_M]
        data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
        park = np.array([0.0, 0.0, PARK_HEIGHT_M])
        self._set_hand_qpos(park, np.array([1.0, 0.0, 0.0, 0.0]))
        data.mocap_pos[scene.mocap_id] = park
        data.mocap_quat[scene.mocap_id] = [1.0, 0.0, 0.0, 0.0]
        data.qpos[scene.joint_qpos_adr] = self.runner.pregrasp_theta
        data.ctrl[scene.actuator_ids] = self.pregrasp_ctrl
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data, self.scene.params.steps(self.protocol.settle_s))
        return float(data.xpos[scene.object_body_id][2])

    def _set_hand_qpos(self, pos: np.ndarray, quat: np.ndarray) -> None:
        adr = self.scene.root_qpos_adr
        self.data.qpos[adr : adr + 3] = pos
        self.data.qpos[adr + 3 : adr + 7] = quat

    def _put_hand(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Teleport the resting hand (open) to the pre-grasp; the object stays as settled."""
        scene, data = self.scene, self.data
        self._set_hand_qpos(pos, quat)
        dof = scene.root_dof_adr
        data.qvel[dof : dof + 6] = 0.0
        data.qpos[scene.joint_qpos_adr] = self.runner.pregrasp_theta
        data.qvel[scene.joint_dof_adr] = 0.0
        data.mocap_pos[scene.mocap_id] = pos
        data.mocap_quat[scene.mocap_id] = quat
        mujoco.mj_forward(self.model, data)

    # --- the recorded phases ------------------------------------------------------------
    def _record(self, schedule: Schedule, settled_z: float) -> _Recording:
        scene, model, data, tscene = self.scene, self.model, self.data, self.tscene
        per_sample, n_samples = schedule.steps_per_sample, schedule.n_samples
        n_taxels, n_act = tscene.layout.n_taxels, len(scene.actuator_ids)
        rec = _Recording.empty(n_samples, n_taxels, len(scene.joint_qpos_adr), n_act)
        touch, actuators, mocap_id = tscene.touch_adr, scene.actuator_ids, scene.mocap_id
        touch_sum, force_sum = np.zeros(n_taxels), np.zeros(n_act)
        lift_end = schedule.phase_end_steps["lift"]
        hand_body, object_body = scene.root_body_id, scene.object_body_id
        for step in range(schedule.n_steps):
            data.ctrl[actuators] = schedule.ctrl[step]
            data.mocap_pos[mocap_id] = schedule.mocap_pos[step]
            mujoco.mj_step(model, data)
            touch_sum += data.sensordata[touch]
            force_sum += data.actuator_force[actuators]
            if step + 1 == lift_end:
                rec.during = self.runner.cameras.capture(data)
            if (step + 1) % per_sample:
                continue
            i = (step + 1) // per_sample - 1
            rec.tactile[i] = touch_sum / per_sample
            rec.actuator_force[i] = force_sum / per_sample
            touch_sum[:], force_sum[:] = 0.0, 0.0
            rec.joints[i] = data.qpos[scene.joint_qpos_adr]
            rec.hand_pos[i], rec.hand_quat[i] = data.xpos[hand_body], data.xquat[hand_body]
            rec.object_pos[i], rec.object_quat[i] = data.xpos[object_body], data.xquat[object_body]
            rec.steps = step + 1
            if simulation_unstable(data):
                rec.unstable = True
                break
        rec.object_rise_m[:] = rec.object_pos[:, 2] - settled_z
        return rec

    # --- labels -----------------------------------------------------------------------
    def _label(
        self,
        plan: GraspPlan,
        schedule: Schedule,
        rec: _Recording,
        images: np.ndarray,
        depth: np.ndarray,
    ) -> TrialRecord:
        protocol, per_sample = self.protocol, schedule.steps_per_sample
        time_s = self.model.opt.timestep * per_sample * np.arange(1, schedule.n_samples + 1)
        ends = {name: steps // per_sample - 1 for name, steps in schedule.phase_end_steps.items()}
        start = ends["wait"]  # the sample at which the lift starts: the reference pose
        slip_m, turn_rad = rec.motion_in_hand(start)
        # Labels from the stored (float32) displacement, so a release's checks, which see
        # only the stored values, find exactly the recorded crossing times.
        slip_m = slip_m.astype(np.float32).astype(np.float64)
        after = np.arange(len(slip_m)) >= start
        slipped = after & (
            (slip_m > protocol.slip_threshold_m) | (turn_rad > protocol.slip_rotation_rad)
        )
        dropped = after & (slip_m > protocol.drop_threshold_m)
        slip_i = _first(slipped)
        drop_i = _first(dropped)
        if rec.unstable:
            reason: FailureReason | None = FailureReason.SIM_UNSTABLE
        elif drop_i is None:
            reason = None
        elif np.nanmax(rec.object_rise_m[start:]) < protocol.lifted_min_m:
            reason = FailureReason.NOT_LIFTED
        elif drop_i <= ends["lift"]:
            reason = FailureReason.DROPPED_DURING_LIFT
        else:
            reason = FailureReason.DROPPED_DURING_HOLD
        return TrialRecord(
            success=reason is None,
            failure_reason=reason,
            slip_onset_s=None if slip_i is None else float(time_s[slip_i]),
            drop_s=None if drop_i is None else float(time_s[drop_i]),
            grasp_height_m=plan.grasp_height_m,
            position_error_m=plan.position_error_m,
            max_slip_m=float(np.nanmax(slip_m[start:])),
            final_rise_m=float(rec.object_rise_m[-1]),
            taxels_at_lift=int(np.count_nonzero(rec.tactile[start] > 0.0)),
            time_s=time_s,
            tactile=rec.tactile.astype(np.float32),
            joints=rec.joints.astype(np.float32),
            actuator_force=rec.actuator_force.astype(np.float32),
            slip_m=slip_m.astype(np.float32),
            object_rise_m=rec.object_rise_m.astype(np.float32),
            images=images,
            depth=depth,
            steps=rec.steps,
        )


def _first(mask: np.ndarray) -> int | None:
    hits = np.flatnonzero(mask)
    return int(hits[0]) if hits.size else None


@dataclass
class _Recording:
    tactile: np.ndarray
    actuator_force: np.ndarray
    joints: np.ndarray
    hand_pos: np.ndarray
    hand_quat: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    object_rise_m: np.ndarray
    during: tuple[np.ndarray, np.ndarray] | None = None
    steps: int = 0
    unstable: bool = False

    @classmethod
    def empty(cls, n: int, n_taxels: int, n_joints: int, n_actuators: int) -> _Recording:
        def nan(*shape: int) -> np.ndarray:
            return np.full(shape, np.nan)

        return cls(
            nan(n, n_taxels),
            nan(n, n_actuators),
            nan(n, n_joints),
            nan(n, 3),
            nan(n, 4),
            nan(n, 3),
            nan(n, 4),
            nan(n),
        )

    def motion_in_hand(self, reference: int) -> tuple[np.ndarray, np.ndarray]:
        """Per sample: distance (m) and angle (rad) of the object's pose in the hand frame
        from its pose at sample ``reference``."""
        valid = np.isfinite(self.hand_quat).all(axis=1)
        quat_hand = np.where(valid[:, None], self.hand_quat, [1.0, 0.0, 0.0, 0.0])
        quat_object = np.where(valid[:, None], self.object_quat, [1.0, 0.0, 0.0, 0.0])
        offset = np.nan_to_num(self.object_pos - self.hand_pos)
        distance, angle = motion_in_frame(quat_hand, quat_object, offset, reference)
        return np.where(valid, distance, np.nan), np.where(valid, angle, np.nan)
