"""TEST FIXTURE ONLY: a tiny real object workdir plus synthetic trial files.

The objects are real (trimesh primitives run through the real object stage), the trials
are random numbers that obey ``schemas/trials.schema.json`` (poses, joint angles inside
the hand's limits with J3 = J2, outcomes with the right nulls). They exercise the
release mechanics only; nothing here is a simulated result and nothing here may ever be
released as data.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import trimesh

from graspdata.atomic import write_json_atomic
from graspdata.config import ObjectSetConfig, ObjectsStageConfig, ProcessingConfig
from graspdata.hands import HandSpec, get_hand
from graspdata.objects.stage import build_objects
from graspdata.release.trials import TRIAL_PARAMS_NAME, params_sha256
from graspdata.schemas import arrow_schema
from graspdata.trial_params import SimParams
from graspdata.workdir import trial_path, trials_dir

FAILURE_REASONS = (
    "pregrasp_collision",
    "no_contact",
    "dropped_under_gravity",
    "dropped_while_shaking",
    "sim_unstable",
)
GRASP_TYPES = ("large_wrap", "precision_sphere", "palmar_pinch", "parallel_extension", "pen_pinch")

# Real settings (a release's trial_params.json must be SimParams field by field); the
# odd check interval marks them, so synthetic trials never share a real run's params hash.
SYNTHETIC_TRIAL_PARAMS: dict[str, Any] = json.loads(SimParams(check_every_steps=7).to_json())


def fast_processing() -> ProcessingConfig:
    """Object processing settings that keep the object stage quick on primitives."""
    return ProcessingConfig.model_validate(
        {
            "point_count": 128,
            "coacd": {"preprocess_resolution": 30, "mcts_iterations": 40, "max_convex_hull": 4},
        }
    )


def write_primitive_meshes(root: Path) -> Path:
    """Four primitives in two family folders (mesh-dir families: ``boxes``, ``round``)."""
    meshes = {
        "boxes/small_box.stl": trimesh.creation.box((0.05, 0.06, 0.08)),
        "boxes/flat_box.stl": trimesh.creation.box((0.12, 0.08, 0.03)),
        "round/can.stl": trimesh.creation.cylinder(radius=0.033, height=0.1, sections=24),
        "round/ball.stl": trimesh.creation.icosphere(subdivisions=2, radius=0.035),
    }
    for relative, mesh in meshes.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        mesh.export(path)
    return root


def build_object_workdir(workdir: Path, mesh_root: Path) -> list[str]:
    """Run the real object stage on the primitives; return the object ids."""
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=write_primitive_meshes(mesh_root))],
        processing=fast_processing(),
    )
    summary = build_objects(workdir, config)
    return [r["object_id"] for r in summary.records]


def _unit_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.astype(np.float32)


def _joint_angles(rng: np.random.Generator, hand: HandSpec, n: int, scale: float) -> np.ndarray:
    """Angles inside the limits (a fraction ``scale`` of the way up) with couplings exact."""
    lower, upper = hand.joint_limits_rad
    theta = lower + (upper - lower) * scale * rng.random((n, hand.n_joints))
    for coupling in hand.couplings:
        follower, leader = hand.joint_index(coupling.follower), hand.joint_index(coupling.leader)
        theta[:, follower] = coupling.ratio * theta[:, leader]
    return np.clip(theta, lower, upper).astype(np.float32)


def _fixed(values: np.ndarray, width: int, valid: np.ndarray | None = None) -> pa.Array:
    mask = None if valid is None else pa.array(~valid)
    flat = pa.array(np.ascontiguousarray(values, dtype=np.float32).ravel())
    return pa.FixedSizeListArray.from_arrays(flat, width, mask=mask)


def _lists(values: np.ndarray, valid: np.ndarray | None = None) -> pa.Array:
    n, width = values.shape
    offsets = pa.array(np.arange(0, (n + 1) * width, width, dtype=np.int32))
    mask = None if valid is None else pa.array(~valid)
    return pa.ListArray.from_arrays(offsets, pa.array(values.ravel()), mask=mask)


def _scalar(values: np.ndarray, valid: np.ndarray) -> pa.Array:
    return pa.array(values.astype(np.float32), mask=~valid)


def synthetic_trials(
    object_id: str,
    n_candidates: int,
    success_rate: float,
    hand: HandSpec,
    seed: int,
    params_hash: str,
) -> pa.Table:
    """A schema-valid random trial table for one object (vectorised: fast at 1M rows)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, n_candidates]))
    n = n_candidates
    index = np.arange(n, dtype=np.int32)
    success = rng.random(n) < success_rate
    reasons = np.array(FAILURE_REASONS, dtype=object)[rng.integers(0, len(FAILURE_REASONS), n)]
    reasons[success] = None
    settled = success | np.isin(reasons, FAILURE_REASONS[1:4])
    gravity = success | np.isin(reasons, FAILURE_REASONS[2:4])
    shaken = success | (reasons == "dropped_while_shaking")
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    pregrasp = _joint_angles(rng, hand, n, 0.3)
    target = _joint_angles(rng, hand, n, 1.0)
    joints = (0.2 * pregrasp + 0.8 * target).astype(np.float32)
    fingers = rng.integers(0, 4, size=(n, len(hand.finger_names))).astype(np.int32)
    finger_lists = pa.ListArray.from_arrays(
        pa.array(np.arange(0, (n + 1) * fingers.shape[1], fingers.shape[1], dtype=np.int32)),
        pa.array(fingers.ravel()),
        mask=pa.array(~settled),
    )
    columns = {
        "grasp_id": pa.array([f"{object_id}-{i:06d}" for i in range(n)]),
        "object_id": pa.array([object_id] * n),
        "candidate_index": pa.array(index),
        "seed": pa.array(rng.integers(0, 2**31, n, dtype=np.int64)),
        "grasp_type": pa.array(np.array(GRASP_TYPES)[rng.integers(0, len(GRASP_TYPES), n)]),
        "wrist_translation": _fixed(0.1 * directions, 3, settled),
        "wrist_quaternion_wxyz": _fixed(_unit_quaternions(rng, n), 4, settled),
        "joint_angles": _lists(joints, settled),
        "pregrasp_wrist_translation": _fixed(0.15 * directions, 3),
        "pregrasp_wrist_quaternion_wxyz": _fixed(_unit_quaternions(rng, n), 4),
        "pregrasp_joint_angles": _lists(pregrasp),
        "target_joint_angles": _lists(target),
        "success": pa.array(success),
        "failure_reason": pa.array(reasons.tolist(), pa.string()),
        "penetration_depth_m": _scalar(np.abs(rng.normal(0.002, 0.001, n)), settled),
        "penetration_volume_m3": _scalar(np.abs(rng.normal(1e-7, 5e-8, n)), settled),
        "object_drift_close_m": _scalar(np.abs(rng.normal(0, 0.005, n)), settled),
        "object_drift_close_rad": _scalar(np.abs(rng.normal(0, 0.05, n)), settled),
        "object_drift_gravity_m": _scalar(np.abs(rng.normal(0, 0.002, n)), gravity),
        "object_drift_gravity_rad": _scalar(np.abs(rng.normal(0, 0.02, n)), gravity),
        "object_drift_shake_m": _scalar(np.abs(rng.normal(0, 0.004, n)), shaken),
        "object_drift_shake_rad": _scalar(np.abs(rng.normal(0, 0.04, n)), shaken),
        "contacts_per_finger": finger_lists,
        "n_contacts": pa.array(fingers.sum(axis=1) + rng.integers(0, 3, n), mask=~settled),
        "sim_steps": pa.array(rng.integers(100, 2000, n, dtype=np.int32)),
        "params_sha256": pa.array([params_hash] * n),
        "mujoco_version": pa.array([mujoco.__version__] * n),
        "hand_name": pa.array([hand.name] * n),
        "hand_version": pa.array([hand.version] * n),
    }
    schema = arrow_schema("trials")
    return pa.table({name: columns[name] for name in schema.names}).cast(schema)


def write_synthetic_trials(
    workdir: Path,
    candidates: Mapping[str, tuple[int, float]],
    seed: int = 0,
    hand_name: str = "dlr_hit_2",
) -> str:
    """Write ``trials/<object_id>.parquet`` for ``{object_id: (n, success_rate)}``.

    Returns the parameter hash the rows carry (that of ``trial_params.json``).
    """
    hand = get_hand(hand_name)
    digest = params_sha256(SYNTHETIC_TRIAL_PARAMS)
    payload = {"params": SYNTHETIC_TRIAL_PARAMS, "params_sha256": digest}
    trials_dir(workdir).mkdir(parents=True, exist_ok=True)
    write_json_atomic(trials_dir(workdir) / TRIAL_PARAMS_NAME, payload)
    for offset, (object_id, (n, rate)) in enumerate(sorted(candidates.items())):
        table = synthetic_trials(object_id, n, rate, hand, seed + offset, digest)
        pq.write_table(table, trial_path(workdir, object_id), compression="zstd")
    return digest
