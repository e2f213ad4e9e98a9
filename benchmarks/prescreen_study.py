"""Kinematic pre-screens (issue #15): how many failing trials can a cheap test skip?

    python benchmarks/prescreen_study.py WORKDIR [--reach-mm 3] [--close-steps 8] [--json OUT]

Reads a simulated workdir (``graspdata run``: objects, candidates and trials with their
labels) and, for every candidate, puts the hand where the trial's closing starts (its
own approach sweep, ``graspdata.sim.trial.approach_pose``). Then it judges the candidate
by tests that cost collision queries instead of physics steps, and compares the verdicts
with the trial labels:

- *reach*: every finger moves kinematically from the pre-grasp θ to the closing target in
  ``--close-steps`` equal steps and stops where its next step would penetrate the object;
  a part (finger or palm) reaches when it stopped there or ends within ``--reach-mm`` of
  the object. Passes when the thumb and one finger reach, or the palm and two fingers.
- *gravity*: the contacts (within reach) of the reach test's final pose must be able to
  hold the object's weight: non-negative forces in their friction cones (8-sided, mu 0.8
  and 0.5) whose sum balances gravity with no torque about the centre of mass (NNLS
  residual of the unit wrench under 0.1).
- *oracle*: the reach rule applied to the contacts the *physics* made when it closed
  (the trial's ``contacts_per_finger``): what a perfect kinematic model of the closing could
  see, at none of its cost.

Per test: recall (successes it passes / all successes), failures it rejects, the MuJoCo
steps of the trials it passes (the trials it would leave to simulate), and the gain in
successes per step if the test were free. The *ceiling* is the gain of a test that
rejects every failure and no success: what skipping failures can give at most. Test
times are CPU medians per candidate (one process).
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
from scipy.optimize import nnls

from graspdata.hands import get_hand
from graspdata.hands.spec import PALM_NAME
from graspdata.objects.mjcf import load_object_spec
from graspdata.sim.object_trials import trial_input
from graspdata.sim.scene import Scene, build_scene
from graspdata.sim.trial import ApproachPose, approach_pose
from graspdata.trial_params import SimParams, read_sim_params
from graspdata.workdir import objects_dir, trials_dir

THUMB = "thumb"


@dataclass(frozen=True)
class ReachVerdict:
    """Which parts reached the object, and why the grasp was rejected (None: it passed)."""

    reaching_parts: tuple[str, ...]
    rejection: str | None

    @property
    def passed(self) -> bool:
        return self.rejection is None


def rejection_reason(reaching_parts: tuple[str, ...]) -> str | None:
    """None when the reaching parts oppose each other, else a sentence saying what reached.

    Opposition is the thumb and at least one finger, or the palm and at least two fingers.
    """
    fingers = [p for p in reaching_parts if p not in (THUMB, PALM_NAME)]
    thumb, palm = THUMB in reaching_parts, PALM_NAME in reaching_parts
    if (thumb and fingers) or (palm and len(fingers) >= 2):
        return None
    reached = []
    if thumb:
        reached.append("the thumb")
    if palm:
        reached.append("the palm")
    reached.append(f"{len(fingers)} finger{'' if len(fingers) == 1 else 's'}")
    verb = "reaches" if len(reached) == 1 and len(fingers) == 1 else "reach"
    return f"{' and '.join(reached)} {verb} the surface"


class ReachTest:
    """The reach test for one scene: a private model copy with widened object margins."""

    def __init__(self, scene: Scene, reach_m: float, close_steps: int) -> None:
        if reach_m < 0.0 or close_steps < 1:
            raise ValueError("the reach test needs reach_m >= 0 and close_steps >= 1")
        self.scene = scene
        self.reach_m = reach_m
        self.close_steps = close_steps
        self.model = copy.copy(scene.model)
        object_geoms = scene.object_geom_ids
        self.model.geom_margin[object_geoms] = np.maximum(
            self.model.geom_margin[object_geoms], reach_m
        )
        self.data = mujoco.MjData(self.model)
        self._n_parts = len(scene.contact_parts)
        self._joint_part = self._joint_parts()

    def _joint_parts(self) -> np.ndarray:
        """Contact-part index of each θ joint (the finger it moves)."""
        model, hand, parts = self.model, self.scene.hand, self.scene.contact_parts
        return np.array(
            [
                parts.index(hand.finger_of_body(model.body(model.joint(name).bodyid[0]).name))
                for name in hand.joint_names
            ],
            dtype=np.intp,
        )

    def verdict(self, pose: ApproachPose) -> ReachVerdict:
        """Close the hand kinematically from the trial's closing start (object at the origin).

        Leaves ``data`` at the final pose with its collisions computed.
        """
        scene, data = self.scene, self.data
        mujoco.mj_resetData(self.model, data)
        root, obj = scene.root_qpos_adr, scene.object_qpos_adr
        data.qpos[root : root + 3] = pose.wrist_pos_m
        data.qpos[root + 3 : root + 7] = pose.wrist_quat_wxyz
        data.qpos[obj : obj + 3] = 0.0
        data.qpos[obj + 3 : obj + 7] = pose.object_quat_wxyz
        start = pose.pregrasp_theta_rad
        closing = pose.target_theta_rad - start
        theta = start.copy()
        moving = np.ones(self._n_parts, dtype=bool)
        moving[scene.contact_parts.index(PALM_NAME)] = False
        stopped = np.zeros(self._n_parts, dtype=bool)
        for step in range(1, self.close_steps + 1):
            trial_theta = np.where(
                moving[self._joint_part],
                start + (step / self.close_steps) * closing,
                theta,
            )
            blocked = self._part_distances(trial_theta) < 0.0
            stop = moving & blocked
            stopped |= stop
            moving &= ~stop
            theta = np.where(moving[self._joint_part], trial_theta, theta)
            if not moving.any():
                break
        reaching = stopped | (self._part_distances(theta) < self.reach_m)
        parts = tuple(p for p, r in zip(scene.contact_parts, reaching, strict=True) if r)
        return ReachVerdict(parts, rejection_reason(parts))

    def _part_distances(self, theta_rad: np.ndarray) -> np.ndarray:
        """Per contact part, the smallest hand-object distance (m) within the margin, else inf."""
        scene, data = self.scene, self.data
        data.qpos[scene.joint_qpos_adr] = theta_rad
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_collision(self.model, data)
        distances = np.full(self._n_parts, np.inf)
        if data.ncon == 0:
            return distances
        geoms, dist = data.contact.geom, data.contact.dist
        parts = scene.geom_part[geoms]
        is_object = scene.geom_is_object[geoms]
        for hand_side, object_side in ((0, 1), (1, 0)):
            pairs = (parts[:, hand_side] >= 0) & is_object[:, object_side]
            np.minimum.at(distances, parts[pairs, hand_side], dist[pairs])
        return distances

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions, unit normals into the object) of the final pose's contacts within reach."""
        scene, data = self.scene, self.data
        if data.ncon == 0:
            return np.empty((0, 3)), np.empty((0, 3))
        geoms, dist = data.contact.geom, data.contact.dist
        normals, positions = data.contact.frame[:, :3], data.contact.pos
        parts, is_object = scene.geom_part[geoms], scene.geom_is_object[geoms]
        near = dist < self.reach_m
        first = (parts[:, 0] >= 0) & is_object[:, 1] & near  # normal points hand -> object
        second = (parts[:, 1] >= 0) & is_object[:, 0] & near
        return (
            np.concatenate([positions[first], positions[second]]),
            np.concatenate([normals[first], -normals[second]]),
        )


_CONE_ANGLES = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)


def gravity_residual(
    positions: np.ndarray, normals: np.ndarray, centre: np.ndarray, friction: float
) -> float:
    """How far friction-cone forces at the contacts fall short of holding the weight (0-1).

    Gravity pulls along world -z (the trial's palm-down scene); torques are scaled by
    5 cm so forces and torques weigh alike. 0: the weight can be held.
    """
    if not len(positions):
        return 1.0
    columns = []
    for point, normal in zip(positions, normals, strict=True):
        helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        tangent = np.cross(normal, helper)
        tangent /= np.linalg.norm(tangent)
        bitangent = np.cross(normal, tangent)
        for angle in _CONE_ANGLES:
            force = normal + friction * (np.cos(angle) * tangent + np.sin(angle) * bitangent)
            columns.append(np.concatenate([force, np.cross(point - centre, force) / 0.05]))
    _, residual = nnls(np.array(columns).T, np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
    return float(residual)


def _oracle_parts(row: dict, scene: Scene) -> tuple[str, ...]:
    counts = row["contacts_per_finger"]
    if counts is None:
        return ()
    return tuple(f for f, n in zip(scene.hand.finger_names, counts, strict=True) if n > 0)


def judge_object(
    object_dir: Path, trials_path: Path, params: SimParams, reach_m: float, close_steps: int
) -> list[dict]:
    """Every candidate of one object judged by each test, beside its trial label and steps."""
    table = pq.read_table(trials_path).to_pylist()
    hand = get_hand(table[0]["hand_name"])
    scene = build_scene(hand, load_object_spec(object_dir), params)
    data = mujoco.MjData(scene.model)
    reach = ReachTest(scene, reach_m, close_steps)
    rows = []
    for row in table:
        pose = approach_pose(scene, trial_input(row), data)
        if pose is None:
            continue
        started = time.process_time()
        verdict = reach.verdict(pose)
        reach_s = time.process_time() - started
        positions, normals = reach.contacts()
        centre = reach.data.xipos[scene.object_body_id]
        residuals = {mu: gravity_residual(positions, normals, centre, mu) for mu in (0.8, 0.5)}
        rows.append(
            {
                "success": bool(row["success"]),
                "steps": int(row["sim_steps"]),
                "reach": verdict.passed,
                "gravity_mu0.8": verdict.passed and residuals[0.8] < 0.1,
                "gravity_mu0.5": verdict.passed and residuals[0.5] < 0.1,
                "oracle": rejection_reason(_oracle_parts(row, scene)) is None,
                "reach_s": reach_s,
                "gravity_s": time.process_time() - started,
            }
        )
    return rows


def summarise(rows: list[dict], test: str) -> dict:
    """Recall, rejected failures, kept steps and the free-test gain of one test."""
    success = np.array([r["success"] for r in rows])
    passed = np.array([r[test] for r in rows])
    steps = np.array([r["steps"] for r in rows], dtype=float)
    recall = float((passed & success).sum() / success.sum())
    kept = float(steps[passed].sum() / steps.sum())
    return {
        "recall": round(recall, 4),
        "failures_rejected": round(float((~passed & ~success).sum() / (~success).sum()), 4),
        "steps_kept": round(kept, 4),
        "gain_if_free": round(recall / kept, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("workdir", type=Path)
    parser.add_argument("--reach-mm", type=float, default=3.0)
    parser.add_argument("--close-steps", type=int, default=8)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    trials = trials_dir(args.workdir)
    params = read_sim_params(trials)
    rows = []
    for path in sorted(trials.glob("*.parquet")):
        rows += judge_object(
            objects_dir(args.workdir) / path.stem,
            path,
            params,
            args.reach_mm / 1000,
            args.close_steps,
        )
    success = np.array([r["success"] for r in rows])
    steps = np.array([r["steps"] for r in rows], dtype=float)
    report = {
        "candidates": len(rows),
        "successes": int(success.sum()),
        "ceiling_gain": round(float(steps.sum() / steps[success].sum()), 3),
        "tests": {
            t: summarise(rows, t) for t in ("reach", "gravity_mu0.8", "gravity_mu0.5", "oracle")
        },
        "reach_ms_median": round(1000 * statistics.median(r["reach_s"] for r in rows), 3),
        "gravity_ms_median": round(1000 * statistics.median(r["gravity_s"] for r in rows), 3),
    }
    print(json.dumps(report, indent=2))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
