"""Evaluate generated grasps: one task per (method, object), cached, merged in input order.

Each task builds the object's scene once (``graspdata.sim.object_trials.ObjectTrials``,
the simulate stage's own code), derives each grasp's trial input
(``graspdata.evaluation.pregrasp``), runs the trial, measures penetration (of the settled
grasp, and of the generated pose as given) and writes its
rows, through ``trial_row``, to ``OUT/shards/<method>/<object_id>.parquet`` with a cache
key (the grasps, the source, the trial parameters, the hand, MuJoCo and the derivation
rule). A rerun with the same inputs reuses every shard, so an interrupted evaluation
resumes and a finished one does no trial twice. Invalid rows are recorded without a
trial. ``OUT/outcomes.parquet`` then holds every input row with its outcome.
"""

from __future__ import annotations

import functools
import hashlib
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import graspdata.evaluation.predictions as preds
from graspdata.atomic import atomic_path, sha256_json
from graspdata.evaluation.pregrasp import (
    PregraspRule,
    clear_pregrasp,
    derive_trial_input,
    trial_seed,
)
from graspdata.evaluation.source import ObjectSource
from graspdata.executors import Executor
from graspdata.hand_folders import HandFolderError
from graspdata.hands import HandSpec, get_hand_of_run
from graspdata.hands.reach import hand_reach_m
from graspdata.hands.spec import load_hand_spec
from graspdata.schemas import arrow_schema
from graspdata.sim.object_trials import ObjectTrials, trial_row
from graspdata.sim.stage import SIM_STAGE_VERSION
from graspdata.tasks import run_tasks
from graspdata.workdir import CACHE_KEY_METADATA, read_cache_key

# 2: the generated pose's own penetration; 3: seeds from the grasp's values
EVALUATION_VERSION = 3
OUTCOMES = "outcomes.parquet"
SHARDS_DIR = "shards"
OUTCOME_SCHEMA = "evaluation-outcomes"
_SETTLED = {
    "wrist_translation": "settled_wrist_translation",
    "wrist_quaternion_wxyz": "settled_wrist_quaternion_wxyz",
    "joint_angles": "settled_joint_angles",
}


@dataclass(frozen=True)
class ObjectEvaluationJob:
    """One method's valid grasps of one object, and where their rows go (picklable)."""

    method: str
    object_id: str
    object_dir: Path
    hand_dir: Path | None
    hand_name: str
    params: Any  # SimParams
    rule: PregraspRule
    penetration: bool
    requests: tuple[preds.GraspRequest, ...]
    shard: Path
    key: str
    # the driver's hand model: a worker with another is refused. Not in ``key`` (which
    # holds the same hash already) nor in any file, so adding it changed no cache key
    hand_sha256: str | None = None


@dataclass(frozen=True)
class ObjectEvaluation:
    """What one task did."""

    method: str
    object_id: str
    n_grasps: int
    n_success: int
    cache_hit: bool
    seconds: float
    sim_steps: int


@functools.cache
def _hand(hand_dir: Path | None, hand_name: str, model_sha256: str | None = None) -> HandSpec:
    """The task's hand: the release's own folder, or the registry's (a worker's own
    ``GRASPDATA_HAND_PATH``, so a missing one is named as such), refused unless its model
    is ``model_sha256``, the one the driver planned with (None: nothing to compare).

    A Ray node resolves either from its own filesystem: another model under the hand's
    name would simulate every grasp with another hand, under the driver's cache key.
    """
    if hand_dir is None:
        return get_hand_of_run(hand_name, model_sha256)
    hand = load_hand_spec(hand_dir)
    if model_sha256 is not None and hand.model_sha256 != model_sha256:
        raise HandFolderError(
            f"hand {hand.name!r} in this worker ({hand_dir}) has model sha256 "
            f"{hand.model_sha256[:12]}…, the run's has {model_sha256[:12]}…: the release's "
            "hand folder differs on this node; give every node the same release at the same "
            "path"
        )
    return hand


def _candidate(request: preds.GraspRequest, trial: Any) -> dict[str, Any]:
    """The candidate row ``trial_row`` expects, from a request and its derived input."""
    return {
        "grasp_id": f"{request.object_id}-{request.grasp_index:06d}",
        "object_id": request.object_id,
        "candidate_index": request.grasp_index,
        "seed": trial.seed,
        "grasp_type": "generated",
        "pregrasp_wrist_translation": list(trial.wrist_pos_m),
        "pregrasp_wrist_quaternion_wxyz": list(trial.wrist_quat_wxyz),
        "pregrasp_joint_angles": list(trial.pregrasp_theta_rad),
        "target_joint_angles": list(trial.target_theta_rad),
    }


def outcome_row(request: preds.GraspRequest, record: dict[str, Any]) -> dict[str, Any]:
    """An outcomes row from a trials-schema record (the settled grasp renamed)."""
    row = {_SETTLED.get(k, k): v for k, v in record.items()}
    for name in ("grasp_id", "candidate_index", "grasp_type"):
        row.pop(name)
    row.update(
        method=request.method,
        object_id=request.object_id,
        grasp_index=request.grasp_index,
        row=request.row,
        valid=True,
        invalid_reason=None,
    )
    return row


def evaluate_object(job: ObjectEvaluationJob) -> ObjectEvaluation:
    """Simulate one method's grasps of one object and write its shard (the task)."""
    started = time.perf_counter()
    hand = _hand(job.hand_dir, job.hand_name, job.hand_sha256)
    trials = ObjectTrials(hand, job.object_dir, job.params)
    params_hash = job.params.params_hash()
    rows = []
    for request in job.requests:
        trial = derive_trial_input(
            hand,
            job.rule,
            np.asarray(request.wrist_translation_m),
            np.asarray(request.wrist_quaternion_wxyz),
            np.asarray(request.joint_angles_rad),
            trial_seed(
                request.object_id,
                np.asarray(request.wrist_translation_m),
                np.asarray(request.wrist_quaternion_wxyz),
                np.asarray(request.joint_angles_rad),
            ),
        )
        trial = clear_pregrasp(trials.scene, trials.data, trial)
        candidate = _candidate(request, trial)
        result = trials.run(candidate)
        penetration = trials.penetration(result) if job.penetration else None
        record = trial_row(candidate, result, hand, params_hash, penetration)
        row = outcome_row(request, record)
        if job.penetration:  # the model's own pose, before the back-off: what it generated
            row["generated_penetration_depth_m"], row["generated_penetration_volume_m3"] = (
                trials.penetration_at(
                    request.wrist_translation_m,
                    request.wrist_quaternion_wxyz,
                    request.joint_angles_rad,
                )
            )
        rows.append(row)
    schema = arrow_schema(OUTCOME_SCHEMA)
    table = pa.Table.from_pylist(rows, schema=schema)
    table = table.replace_schema_metadata({CACHE_KEY_METADATA: job.key.encode()})
    with atomic_path(job.shard) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return ObjectEvaluation(
        job.method,
        job.object_id,
        len(rows),
        sum(r["success"] for r in rows),
        False,
        time.perf_counter() - started,
        sum(r["sim_steps"] for r in rows),
    )


def _invalid_row(method: str, object_id: str, index: int | None, row: int, reason: str) -> dict:
    return {
        "method": method,
        "object_id": object_id,
        "grasp_index": index,
        "row": row,
        "valid": False,
        "invalid_reason": reason,
        "success": False,
        "failure_reason": preds.INVALID,
    }


@dataclass
class PlannedEvaluation:
    """The input rows, the tasks to run and the invalid rows, before any trial."""

    inputs: pa.Table  # every prediction row, files in order (the user's columns only)
    jobs: list[ObjectEvaluationJob]
    invalid: list[dict[str, Any]]
    key: str = ""  # what the outcomes depend on: the protocol, the tasks, the input rows


def _shard_path(out_dir: Path, method: str, object_id: str) -> Path:
    folder = hashlib.sha256(method.encode()).hexdigest()[:12]
    return Path(out_dir) / SHARDS_DIR / folder / f"{object_id}.parquet"


class PredictionSet(NamedTuple):
    """One predictions file: its rows and its method name (``named``: given by the user,
    so it wins over a ``method`` column; otherwise the file's name, the column's fallback)."""

    table: pa.Table
    method: str
    named: bool = False


def plan_evaluation(
    tables: Sequence[PredictionSet],
    source: ObjectSource,
    out_dir: Path,
    rule: PregraspRule,
    penetration: bool,
) -> PlannedEvaluation:
    """Check every row and group the valid ones into (method, object) tasks.

    A grasp is known by (method, object, grasp_index): a second row with the same three
    is invalid (its record would collide with the first one's).
    """
    hand = source.hand()
    lower, upper = hand.joint_limits_rad
    known = set(source.object_dirs)
    reach_m, approach_m = hand_reach_m(hand), max(rule.backoff_m, source.params.approach_distance_m)
    reach = {
        object_id: preds.WristReach(
            source.object_radii_m.get(object_id, math.inf), reach_m, approach_m
        )
        for object_id in known
    }
    groups: dict[tuple[str, str], list[preds.GraspRequest]] = {}
    invalid: list[dict[str, Any]] = []
    first_row: dict[tuple[str, str, int], int] = {}
    counters: dict[tuple[str, str], int] = {}
    offset = 0
    for table, default_method, named in tables:
        methods = preds.method_column(table, default_method, given=named)
        objects = preds.object_ids(table)
        indices = preds.grasp_indices(table, methods, objects, counters)
        for i in range(table.num_rows):
            row, method, object_id, index = offset + i, methods[i], objects[i], indices[i]
            values = preds.row_values(table, i)
            checked, reason = preds.check_row(values, known, lower, upper, reach)
            if checked is not None and isinstance(index, str):
                checked, reason = None, index
            if checked is not None and (method, object_id, index) in first_row:
                first = first_row[(method, object_id, index)]
                checked, reason = None, preds.duplicate_reason(index, first)
            if checked is None:
                number = index if isinstance(index, int) else None
                invalid.append(_invalid_row(method, object_id, number, row, str(reason)))
                continue
            first_row[(method, object_id, index)] = row
            translation, quaternion, theta = checked
            groups.setdefault((method, object_id), []).append(
                preds.GraspRequest(
                    row,
                    method,
                    object_id,
                    int(index),
                    tuple(float(v) for v in translation),
                    tuple(float(v) for v in quaternion),
                    tuple(float(v) for v in theta),
                )
            )
        offset += table.num_rows
    if offset == 0:
        raise preds.PredictionsError("the predictions hold no rows: nothing to evaluate")
    common = {
        "version": EVALUATION_VERSION,
        "trial_version": SIM_STAGE_VERSION,
        "source": source.identity,
        "params_sha256": source.params.params_hash(),
        "hand_sha256": hand.model_sha256,
        "mujoco": mujoco.__version__,
        "rule": rule.describe(),
        "penetration": penetration,
    }
    jobs = []
    for (method, object_id), requests in groups.items():
        grasps = [_request_json(r) for r in requests]
        key = sha256_json({**common, "method": method, "object_id": object_id, "grasps": grasps})
        jobs.append(
            ObjectEvaluationJob(
                method,
                object_id,
                source.object_dirs[object_id],
                source.hand_dir,
                source.hand_name,
                source.params,
                rule,
                penetration,
                tuple(requests),
                _shard_path(out_dir, method, object_id),
                key,
                hand.model_sha256,
            )
        )
    merged = preds.concat([t.table for t in tables], "the predictions")
    key = sha256_json(
        {
            **common,
            "tasks": [job.key for job in jobs],
            "invalid": invalid,
            "inputs": _table_sha256(merged),
        }
    )
    return PlannedEvaluation(merged, jobs, invalid, key)


def _table_sha256(table: pa.Table) -> str:
    sink = pa.BufferOutputStream()
    with pa.ipc.new_stream(sink, table.schema) as writer:
        writer.write_table(table)
    return hashlib.sha256(sink.getvalue()).hexdigest()


def _request_json(request: preds.GraspRequest) -> list[Any]:
    """What a grasp's trial depends on: its identity and values, not its row."""
    return [
        request.grasp_index,
        list(request.wrist_translation_m),
        list(request.wrist_quaternion_wxyz),
        list(request.joint_angles_rad),
    ]


def run_planned(
    plan: PlannedEvaluation, executor: Executor | None, show_progress: bool
) -> tuple[list[ObjectEvaluation], dict[str, str]]:
    """Run the tasks whose shards are not current; (what each did, failures by task)."""
    done, pending = [], []
    for job in plan.jobs:
        if job.shard.is_file() and read_cache_key(job.shard) == job.key:
            table = pq.read_table(job.shard, columns=["success", "sim_steps"])
            n_success = int(np.sum(table.column("success").to_numpy()))
            steps = int(np.nansum(table.column("sim_steps").to_numpy(zero_copy_only=False)))
            done.append(
                ObjectEvaluation(
                    job.method, job.object_id, table.num_rows, n_success, True, 0.0, steps
                )
            )
        else:
            pending.append(job)
    results = run_tasks(
        evaluate_object,
        pending,
        executor,
        "evaluate",
        show_progress,
        weight=lambda job: len(job.requests),
        unit="grasps",
        already_done=sum(o.n_grasps for o in done),
    )
    failures = {
        f"{pending[i].method}/{pending[i].object_id}": error for i, error in results.errors.items()
    }
    return done + results.in_order(), failures


def merge_outcomes(plan: PlannedEvaluation, out_dir: Path) -> pa.Table:
    """Every input row with its outcome, in input order (the prediction's columns first).

    A shard's rows are its job's requests in order; their ``row`` is taken from this
    plan, so a cached shard serves the same grasps at other rows of the predictions.
    """
    schema = arrow_schema(OUTCOME_SCHEMA)
    parts = []
    for job in plan.jobs:
        shard = pq.read_table(job.shard).cast(schema)
        rows = pa.array([r.row for r in job.requests], pa.int64())
        parts.append(shard.set_column(schema.get_field_index("row"), schema.field("row"), rows))
    parts.append(pa.Table.from_pylist(plan.invalid, schema=schema))
    outcomes = pa.concat_tables(parts).sort_by("row")
    if outcomes.column("row").to_pylist() != list(range(plan.inputs.num_rows)):
        raise RuntimeError(f"{out_dir}: an evaluation task did not finish; rerun to resume")
    own = {"method", "grasp_index", "object_id"}
    columns, names = [], []
    taken = set(schema.names)
    for name in plan.inputs.column_names:
        if name in own:
            continue
        renamed = name
        while renamed in taken:  # a prediction column named like an outcome column
            renamed = f"input_{renamed}"
        taken.add(renamed)
        columns.append(plan.inputs.column(name))
        names.append(renamed)
    merged = pa.table(columns + outcomes.columns, names=names + outcomes.column_names)
    merged = merged.replace_schema_metadata({CACHE_KEY_METADATA: plan.key.encode()})
    with atomic_path(Path(out_dir) / OUTCOMES) as tmp:
        pq.write_table(merged, tmp, compression="zstd")
    return merged
