"""A generated grasp as the validation trial's input: derive the pre-grasp it lacks.

A grasp generator gives the final grasp (wrist pose and θ), the simulate stage's trial
wants a pre-grasp and a closing target (``graspdata.sim.trial.TrialInput``). The rule,
for any hand (the joints' closing directions come from its kinematics,
``graspdata.hands.opening``):

- **wrist**: the generated pose backed off along the palm normal by the source's trial
  ``approach_distance_m`` (4 cm by default, also the sampler's ``approach_offset_m``;
  ``[evaluate] backoff_m`` overrides it). The trial's
  sweep then moves the hand forward at most that far, so it ends at the generated pose,
  or ``approach_clearance_m`` short of first contact when the opened hand touches earlier;
- **pre-grasp θ**: every flexion joint opened to ``open_fraction`` (6 %, the middle of the
  sampler's open preshapes) of its range from its open limit, unless the generated θ is
  more open already; spread and opposition joints keep the generated value;
- **target θ**: the generated θ with every flexion joint ``squeeze_margin_rad`` further
  closed (0.2 rad: the median by which the sampler's closing targets overshoot the
  settled grasps of the quickstart's successes), clipped to the limits, couplings kept.
  Position servos that aim beyond contact are what squeeze the object, as in the trial;
- **clearing**: when the opened hand at the backed-off pose still touches the object
  (the trial's own pre-grasp test), each touching finger's other actuated joints (spread,
  opposition: a thumb opposed in front of the palm) are swung, one at a time, to the
  nearer of their limits at which that finger clears the object. Only the pre-grasp
  changes; the closing ramp brings them back to the generated values;
- **seed** (the shake's phases): from the object and the grasp's values, so the same grasp
  gets the same shake in every method and row order (common random numbers).

Then the trial runs unchanged: close and settle, gravity, shake, and the penetration of
the settled grasp against the mesh.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, replace

import mujoco
import numpy as np

from graspdata.hands.opening import closing_directions, joint_fingers
from graspdata.hands.spec import HandSpec
from graspdata.rotations import rotate
from graspdata.sim.scene import Scene
from graspdata.sim.trial import TrialInput, pregrasp_penetration


@dataclass(frozen=True)
class PregraspRule:
    """The numbers of the derivation (recorded with every evaluation).

    Built from the ``[evaluate]`` settings by ``rule_for``; their defaults live there.
    """

    backoff_m: float
    open_fraction: float
    squeeze_margin_rad: float

    def describe(self) -> dict[str, float]:
        return asdict(self)


def trial_seed(
    object_id: str,
    wrist_translation_m: np.ndarray,
    wrist_quaternion_wxyz: np.ndarray,
    theta_rad: np.ndarray,
) -> int:
    """A 63-bit seed from the object and the grasp's own values (as float32), not from the
    method's name or the row's place: two methods that generate the same grasp, or one
    file in another row order, get the same shake (common random numbers), so a
    comparison sees the grasps' difference and not the seeds'."""
    digest = hashlib.sha256(object_id.encode())
    for values in (wrist_translation_m, wrist_quaternion_wxyz, theta_rad):
        digest.update(np.ascontiguousarray(values, dtype="<f4").tobytes())
    return int.from_bytes(digest.digest()[:8], "little") >> 1


def derive_trial_input(
    hand: HandSpec,
    rule: PregraspRule,
    wrist_translation_m: np.ndarray,
    wrist_quaternion_wxyz: np.ndarray,
    theta_rad: np.ndarray,
    seed: int,
) -> TrialInput:
    """The trial input of one generated grasp (see the module docstring)."""
    direction = closing_directions(hand).astype(np.float64)
    lower, upper = hand.joint_limits_rad
    open_limit = np.where(direction > 0, lower, upper)
    opened = open_limit + direction * rule.open_fraction * (upper - lower)
    flexion = direction != 0
    more_open = direction * (theta_rad - opened) < 0  # generated θ already beyond it
    pre = np.where(flexion & ~more_open, opened, theta_rad)
    target = np.where(flexion, theta_rad + direction * rule.squeeze_margin_rad, theta_rad)
    approach = rotate(wrist_quaternion_wxyz, np.asarray(hand.approach_axis))
    start = np.asarray(wrist_translation_m, dtype=np.float64) - rule.backoff_m * approach
    return TrialInput(
        wrist_pos_m=_floats32(start),
        wrist_quat_wxyz=_floats32(wrist_quaternion_wxyz),
        pregrasp_theta_rad=_floats32(hand.clip_to_limits(hand.enforce_coupling(pre))),
        target_theta_rad=_floats32(hand.clip_to_limits(hand.enforce_coupling(target))),
        seed=seed,
    )


def clear_pregrasp(scene: Scene, data: mujoco.MjData, candidate: TrialInput) -> TrialInput:
    """``candidate`` with touching fingers' spread/opposition joints swung clear, if needed."""
    hand, tolerance = scene.hand, scene.params.pregrasp_tolerance_m
    depth, touching = pregrasp_penetration(scene, candidate, data)
    if depth <= tolerance:
        return candidate
    direction, fingers = closing_directions(hand), joint_fingers(hand)
    lower, upper = hand.joint_limits_rad
    actuated = set(hand.actuated_indices.tolist())
    theta = np.asarray(candidate.pregrasp_theta_rad, dtype=np.float64)
    for finger in sorted(touching & set(hand.finger_names)):
        swing = [i for i in actuated if fingers[i] == finger and direction[i] == 0]
        for index in sorted(swing):
            for value in sorted((lower[index], upper[index]), key=lambda v: abs(v - theta[index])):
                tried = theta.copy()
                tried[index] = value
                option = replace(
                    candidate, pregrasp_theta_rad=_floats32(hand.enforce_coupling(tried))
                )
                _, still = pregrasp_penetration(scene, option, data)
                if finger not in still:
                    theta, candidate = tried, option
                    break
            if finger not in pregrasp_penetration(scene, candidate, data)[1]:
                break
    return candidate


def _floats32(values: np.ndarray) -> tuple[float, ...]:
    """Rounded to float32 before use, so the recorded input is exactly what ran."""
    return tuple(float(v) for v in np.asarray(values, dtype=np.float32))
