"""Everything a release is made of, decided before a byte is written.

``plan_release`` reads the object table and the trial counts, applies the filter,
resolves seeds and the hand, and fixes the experience order. The filter and split are
recomputed from the trials and the config every time (they are cheap and
deterministic), so a stale intermediate file can never leak into a release.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.config import (
    SEMVER_PATTERN,
    FilterStageConfig,
    PipelineConfig,
    ReleaseStageConfig,
    SplitStageConfig,
)
from graspdata.hands import HandSpec, get_hand
from graspdata.objects.table import read_records, table_path
from graspdata.release import layout
from graspdata.release.filter import FilterResult, ObjectDecision, filter_objects
from graspdata.release.order import OrderError, experience_order, order_rule
from graspdata.release.split import SplitSettings, expected_counts
from graspdata.release.trials import (
    TrialCounts,
    read_trial_counts,
    read_trial_params,
)
from graspdata.stage import StageInputError
from graspdata.workdir import candidates_dir, trial_path, trials_dir

log = logging.getLogger(__name__)


class PlanError(StageInputError):
    """A workdir or config from which no release can be planned (one line)."""


@dataclass(frozen=True)
class ReleasePlan:
    """The decisions of a release; the writer only carries them out."""

    workdir: Path
    config: PipelineConfig
    name: str
    version: str
    license: str
    object_rows: tuple[dict[str, Any], ...]
    filter_result: FilterResult
    experience_order: tuple[str, ...]
    order_rule: dict[str, Any]
    split: SplitSettings
    max_rows_per_file: int
    hand: HandSpec
    trial_params: dict[str, Any]
    params_sha256: str


def check_version(version: str) -> str:
    """``version`` if it is a semantic version (MAJOR.MINOR.PATCH[-pre][+build])."""
    if not re.match(SEMVER_PATTERN, version):
        raise PlanError(f"{version!r} is not a semantic version (MAJOR.MINOR.PATCH)")
    return version


def effective_config(config: PipelineConfig) -> PipelineConfig:
    """``config`` with default filter, split and release sections where it has none."""
    return config.model_copy(
        update={
            "filter": config.filter or FilterStageConfig(),
            "split": config.split or SplitStageConfig(),
            "release": config.release or ReleaseStageConfig(),
        }
    )


def split_settings(config: PipelineConfig) -> SplitSettings:
    """The split rule of ``config``, with the pipeline seed where the split has none."""
    split = config.split or SplitStageConfig()
    seed = split.seed if split.seed is not None else config.pipeline.seed
    return SplitSettings(split.ratios, seed, split.include_failures)


def object_decisions(
    workdir: Path, config: PipelineConfig
) -> tuple[list[dict[str, Any]], FilterResult]:
    """The object table and the filter's decision for each of its objects."""
    records = read_records(workdir)
    if not records:
        raise PlanError(f"{table_path(workdir)}: no object table (run the objects stage first)")
    counts: dict[str, TrialCounts] = {}
    unsimulated = []
    for record in records:
        path = trial_path(workdir, record["object_id"])
        if path.is_file():
            counts[record["object_id"]] = read_trial_counts(path)
        elif record["status"] != "rejected" and _has_candidates(workdir, record["object_id"]):
            unsimulated.append(record["object_id"])
    if unsimulated:  # a release without them would lack them for good
        shown = ", ".join(unsimulated[:5]) + (" …" if len(unsimulated) > 5 else "")
        raise PlanError(
            f"{len(unsimulated)} object(s) have candidates but no trials ({shown}): their "
            "simulation failed or has not run; run graspdata simulate (or rerun graspdata "
            "run) first"
        )
    known = {r["object_id"] for r in records}
    for path in sorted(trials_dir(workdir).glob("*.parquet")):
        if path.stem not in known:
            log.warning("%s: object not in the object table; its trials are ignored", path)
    return records, filter_objects(records, counts, config.filter or FilterStageConfig())


def _has_candidates(workdir: Path, object_id: str) -> bool:
    return (candidates_dir(workdir) / f"{object_id}.parquet").is_file()


def decision_row(
    record: dict[str, Any], decision: ObjectDecision, settings: SplitSettings
) -> dict[str, Any]:
    """A release-objects row as known before writing (split sizes from the counts).

    ``experience_index`` and the grasp location are filled in by the writer.
    """
    n_failure = decision.n_candidates - decision.n_success if settings.include_failures else 0
    sizes: tuple[int | None, ...] = (None, None, None)
    if decision.kept:
        sizes = expected_counts(
            decision.n_success, n_failure, settings.fractions, settings.stratified
        )
    return {
        **record,
        "kept": decision.kept,
        "drop_reason": decision.drop_reason,
        "n_candidates": decision.n_candidates,
        "n_success": decision.n_success,
        "yield": decision.yield_fraction,
        "experience_index": None,
        "n_train": sizes[0],
        "n_val": sizes[1],
        "n_test": sizes[2],
        "grasps_file": None,
        **dict.fromkeys(layout.ROW_GROUP_COLUMNS.values()),
    }


def _trial_hand(workdir: Path, object_id: str) -> HandSpec:
    path = trial_path(workdir, object_id)
    first = pq.read_table(path, columns=["hand_name", "hand_version"]).slice(0, 1).to_pylist()[0]
    try:
        hand = get_hand(first["hand_name"])
    except KeyError as error:
        raise PlanError(f"{path}: {error.args[0]}") from None
    if hand.version != first["hand_version"]:
        raise PlanError(
            f"{path}: trials used {hand.name} {first['hand_version']} but this package ships "
            f"{hand.version}; the release would describe another hand model"
        )
    return hand


def plan_release(workdir: Path, config: PipelineConfig, version: str | None = None) -> ReleasePlan:
    """Decide the release of ``workdir`` under ``config`` (``version`` overrides it)."""
    workdir = Path(workdir)
    config = effective_config(config)
    release = config.release
    assert release is not None
    if version is not None:
        release = release.model_copy(update={"version": check_version(version)})
        config = config.model_copy(update={"release": release})
    records, result = object_decisions(workdir, config)
    if not result.kept_ids:
        raise PlanError(f"{workdir}: no object passes the filter; nothing to release")
    settings = split_settings(config)
    rows = [decision_row(r, d, settings) for r, d in zip(records, result.decisions, strict=True)]
    order_seed = release.order.seed if release.order.seed is not None else config.pipeline.seed
    try:
        order = experience_order([r for r in rows if r["kept"]], release.order, order_seed)
    except OrderError as error:
        raise PlanError(f"release.order: {error}") from None
    params = read_trial_params(workdir)
    return ReleasePlan(
        workdir=workdir,
        config=config,
        name=release.name or config.pipeline.name,
        version=release.version,
        license=release.license,
        object_rows=tuple(rows),
        filter_result=result,
        experience_order=tuple(order),
        order_rule=order_rule(release.order, config.pipeline.seed),
        split=settings,
        max_rows_per_file=release.max_rows_per_file,
        hand=_trial_hand(workdir, order[0]),
        trial_params=params,
        params_sha256=params["params_sha256"],
    )
