"""One object's trials: the job a worker gets, the reusable scene, and the trial's record.

Shared by the simulate stage (``graspdata.sim.stage``), its chunked runner
(``graspdata.sim.chunks``) and replay: every trial of a candidate runs through
:class:`ObjectTrials` and becomes a row by :func:`trial_row`, whoever asks for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import trimesh

from graspdata.hands import HandSpec
from graspdata.objects.mjcf import VISUAL_MESH, load_object_spec
from graspdata.sim.penetration import PenetrationTarget, grasp_penetration
from graspdata.sim.scene import Scene, build_scene
from graspdata.sim.trial import Phase, TrialInput, TrialResult, run_trial
from graspdata.trial_params import SimParams

SCHEMA_NAME = "trials"


@dataclass(frozen=True)
class SimulateJob:
    """Everything a worker needs to simulate one object's candidates (picklable)."""

    object_id: str
    object_dir: Path
    candidates_path: Path
    hand_name: str
    params: SimParams
    penetration: bool
    out_dir: Path
    hand_sha256: str | None = None  # the driver's model: a worker with another is refused


def trial_input(row: dict[str, Any], prefix: str = "pregrasp_") -> TrialInput:
    """The physics input of a candidate row (float32 values, exactly as stored): the
    ``<prefix>wrist_translation``, ``..._quaternion_wxyz`` and ``...joint_angles`` columns."""
    return TrialInput(
        wrist_pos_m=tuple(row[f"{prefix}wrist_translation"]),
        wrist_quat_wxyz=tuple(row[f"{prefix}wrist_quaternion_wxyz"]),
        pregrasp_theta_rad=tuple(row[f"{prefix}joint_angles"]),
        target_theta_rad=tuple(row["target_joint_angles"]),
        seed=int(row["seed"]),
    )


def settled_grasp_input(row: dict[str, Any]) -> TrialInput:
    """A trial row's settled grasp (wrist pose, θ) with its closing target, for a hold test."""
    return trial_input(row, prefix="")


def float32_list(values: tuple[float, ...] | None) -> list[float] | None:
    """``values`` at the float32 precision the trial rows store (None stays None)."""
    return None if values is None else np.asarray(values, dtype=np.float32).tolist()


def trial_outcome(result: TrialResult) -> dict[str, Any]:
    """A trial's label and settled grasp, as its row stores them (what replay compares)."""
    return {
        "success": bool(result.success),
        "failure_reason": None if result.failure_reason is None else str(result.failure_reason),
        "wrist_translation": float32_list(result.settled_wrist_pos_m),
        "wrist_quaternion_wxyz": float32_list(result.settled_wrist_quat_wxyz),
        "joint_angles": float32_list(result.settled_theta_rad),
    }


def _phase_value(values: dict[str, float], phase: Phase) -> float | None:
    value = values.get(phase)
    return None if value is None else float(value)


def trial_row(
    candidate: dict[str, Any],
    result: TrialResult,
    hand: HandSpec,
    params_sha256: str,
    penetration: tuple[float, float] | None,
) -> dict[str, Any]:
    """One row of the trials table from a candidate row and its trial result."""
    settled = result.settled_wrist_pos_m is not None
    contacts = result.contacts_per_part
    return {
        **{name: candidate[name] for name in _CANDIDATE_COLUMNS},
        **trial_outcome(result),
        "penetration_depth_m": None if penetration is None else penetration[0],
        "penetration_volume_m3": None if penetration is None else penetration[1],
        **{
            f"object_drift_{phase}_{unit}": _phase_value(values, Phase(phase))
            for phase in ("close", "gravity", "shake")
            for unit, values in (("m", result.drift_m), ("rad", result.drift_rad))
        },
        "contacts_per_finger": [int(contacts.get(f, 0)) for f in hand.finger_names]
        if settled and contacts
        else None,
        "n_contacts": int(sum(contacts.values())) if settled and contacts else None,
        "sim_steps": int(result.steps),
        "params_sha256": params_sha256,
        "mujoco_version": mujoco.__version__,
        "hand_name": hand.name,
        "hand_version": hand.version,
    }


_CANDIDATE_COLUMNS = (
    "grasp_id",
    "object_id",
    "candidate_index",
    "seed",
    "grasp_type",
    "pregrasp_wrist_translation",
    "pregrasp_wrist_quaternion_wxyz",
    "pregrasp_joint_angles",
    "target_joint_angles",
)


class ObjectTrials:
    """One object's scene, reusable ``MjData`` and penetration target, for many trials."""

    def __init__(self, hand: HandSpec, object_dir: Path, params: SimParams) -> None:
        self.hand = hand
        self.params = params
        self.scene: Scene = build_scene(hand, load_object_spec(object_dir), params)
        self.data = mujoco.MjData(self.scene.model)
        self._scratch = mujoco.MjData(self.scene.model)
        self._object_dir = Path(object_dir)
        self._target: PenetrationTarget | None = None

    @property
    def target(self) -> PenetrationTarget:
        if self._target is None:
            mesh = trimesh.load(self._object_dir / VISUAL_MESH, force="mesh")
            self._target = PenetrationTarget.from_mesh(mesh)
        return self._target

    def run(self, candidate: dict[str, Any]) -> TrialResult:
        """Simulate one candidate row."""
        return run_trial(self.scene, trial_input(candidate), self.data)

    def penetration(self, result: TrialResult) -> tuple[float, float] | None:
        """(depth m, volume m3) of the settled grasp; None when there is none."""
        if result.settled_wrist_pos_m is None:
            return None
        return self.penetration_at(
            result.settled_wrist_pos_m, result.settled_wrist_quat_wxyz, result.settled_theta_rad
        )

    def penetration_at(
        self,
        wrist_pos_m: tuple[float, ...],
        wrist_quat_wxyz: tuple[float, ...],
        theta_rad: tuple[float, ...],
    ) -> tuple[float, float]:
        """(depth m, volume m3) of the hand at any pose (the evaluation's generated grasp)."""
        measured = grasp_penetration(
            self.scene, self.target, wrist_pos_m, wrist_quat_wxyz, theta_rad, self._scratch
        )
        return float(measured.depth_m), float(measured.volume_m3)
