"""The simulation stage's output as the release reads it: ``WORKDIR/trials/``.

``<object_id>.parquet`` holds one row per simulated candidate (``schemas/trials.schema.json``)
and ``trial_params.json`` the settings with their hash (``schemas/trial-params.schema.json``):
the sha256 of the canonical JSON of ``params``, which every row carries as ``params_sha256``.
The reader checks the contract at the boundary (Arrow schema, ids, parameter hash) so a
release never silently mixes trials of other settings.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from graspdata.atomic import sha256_json
from graspdata.schemas import arrow_schema, format_at_least, load_schema
from graspdata.stage import StageInputError
from graspdata.workdir import trials_dir

TRIAL_PARAMS_NAME = "trial_params.json"
TRIALS_SCHEMA = "trials"
TRIAL_PARAMS_SCHEMA = "trial-params"


class TrialsError(StageInputError):
    """Trial files that break the input contract; the message names the file."""


# The grasp release format from which ``params`` must be ``SimParams`` field by field;
# earlier formats published only "an object" (their readers never replay from it alone).
TYPED_PARAMS_SINCE_FORMAT = "3.1.0"


def trial_params_problems(payload: Any, format_version: str | None = None) -> list[str]:
    """Why a ``trial_params.json`` payload is unusable: schema, then its own hash.

    ``format_version``: a release's; one older than ``TYPED_PARAMS_SINCE_FORMAT`` is
    checked against the contract it was written with (``params`` any object).
    """
    import jsonschema  # on use only: readers that never validate stay light

    schema = load_schema(TRIAL_PARAMS_SCHEMA)
    if format_version is not None and not format_at_least(
        format_version, TYPED_PARAMS_SINCE_FORMAT
    ):
        schema = {**schema, "properties": {**schema["properties"], "params": {"type": "object"}}}
    validator = jsonschema.Draft202012Validator(schema)
    problems = [error.message for error in validator.iter_errors(payload)]
    if not problems and params_sha256(payload["params"]) != payload["params_sha256"]:
        problems.append("params do not match their params_sha256")
    return problems


def read_trial_params(workdir: Path) -> dict[str, Any]:
    """The trial settings of a workdir: ``{"params": {...}, "params_sha256": ...}``."""
    path = trials_dir(workdir) / TRIAL_PARAMS_NAME
    try:
        payload = json.loads(path.read_text())
    except FileNotFoundError:
        raise TrialsError(f"{path}: no such file (run the simulation stage first)") from None
    except json.JSONDecodeError as error:
        raise TrialsError(f"{path}: not valid JSON ({error})") from None
    problems = trial_params_problems(payload)
    if problems:
        raise TrialsError(f"{path}: {'; '.join(problems)}")
    return payload


@dataclass(frozen=True)
class TrialCounts:
    """Candidates and successes of one object's trial file."""

    n_candidates: int
    n_success: int


def _check_schema(path: Path, schema: pa.Schema) -> None:
    expected = arrow_schema(TRIALS_SCHEMA)
    if schema.names != expected.names:
        missing = [n for n in expected.names if n not in schema.names]
        extra = [n for n in schema.names if n not in expected.names]
        detail = f"missing {missing}" if missing else f"unexpected {extra}" if extra else "order"
        raise TrialsError(f"{path}: columns differ from schemas/trials.schema.json ({detail})")
    for field in expected:
        actual = schema.field(field.name).type
        if actual != field.type:
            raise TrialsError(f"{path}: column {field.name!r} is {actual}, expected {field.type}")


def read_trial_counts(path: Path) -> TrialCounts:
    """Candidates and successes of a trial file, reading only its ``success`` column."""
    _check_schema(path, pq.read_schema(path))
    success = pq.read_table(path, columns=["success"]).column("success")
    return TrialCounts(len(success), int(pc.sum(success).as_py() or 0))


def expected_grasp_ids(object_id: Any, candidate_index: Any) -> pa.ChunkedArray:
    """``<object_id>-<candidate_index:06d>`` per row (object_id: a column or one scalar):
    the grasp id rule that trials and releases follow."""
    index = pc.utf8_lpad(pc.cast(candidate_index, pa.string()), 6, "0")
    return pc.binary_join_element_wise(object_id, index, "-")


def read_trials(path: Path, object_id: str, expected_params_sha256: str) -> pa.Table:
    """One object's trials, checked against the contract and sorted by ``candidate_index``.

    Checks: the Arrow schema, that every row belongs to ``object_id``, unique candidate
    indices, grasp ids of the form ``<object_id>-<candidate_index:06d>``, a
    ``failure_reason`` exactly where ``success`` is false (the data card counts the
    failures of unreleased trials by their reasons, which ``graspdata check`` holds to
    ``n_candidates - n_success``) and one parameter hash equal to that of
    ``trial_params.json``.
    """
    _check_schema(path, pq.read_schema(path))
    table = pq.read_table(path).cast(arrow_schema(TRIALS_SCHEMA))
    if table.num_rows == 0:
        return table
    ids = pc.unique(table.column("object_id")).to_pylist()
    if ids != [object_id]:
        raise TrialsError(f"{path}: object_id values {ids[:3]} != file name {object_id!r}")
    indices = table.column("candidate_index")
    if len(pc.unique(indices)) != table.num_rows:
        raise TrialsError(f"{path}: candidate_index values repeat")
    expected_ids = expected_grasp_ids(pa.scalar(object_id), indices)
    bad = pc.invert(pc.equal(table.column("grasp_id"), expected_ids))
    if pc.any(bad).as_py():
        first = table.column("grasp_id").filter(bad)[0].as_py()
        raise TrialsError(f"{path}: grasp_id {first!r} is not <object_id>-<candidate_index:06d>")
    disagree = pc.equal(table.column("success"), pc.is_valid(table.column("failure_reason")))
    if pc.any(disagree).as_py():
        first = table.filter(disagree).slice(0, 1).to_pylist()[0]
        raise TrialsError(
            f"{path}: grasp {first['grasp_id']}: success {first['success']} with failure_reason "
            f"{first['failure_reason']!r} (a failure_reason exactly when success is false: "
            "schemas/trials.schema.json)"
        )
    hashes = pc.unique(table.column("params_sha256")).to_pylist()
    if hashes != [expected_params_sha256]:
        raise TrialsError(
            f"{path}: params_sha256 {hashes[:2]} != sha256 of trial_params.json "
            f"({expected_params_sha256})"
        )
    return table.take(pc.sort_indices(table, [("candidate_index", "ascending")]))


def params_sha256(params: dict[str, Any]) -> str:
    """The ``params_sha256`` of a ``params`` object (as ``SimParams.params_hash`` computes it)."""
    return sha256_json(params)
