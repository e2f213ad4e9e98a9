"""The evaluate stage: run any method's generated grasps through the simulate protocol.

Registered like every stage, so ``graspdata evaluate`` (and ``graspdata.evaluate``) run
through the runner: the output folder is the stage's workdir (its lock, its run log),
the executor is the runner's (local pool or Ray), and a rerun reuses every finished
(method, object) shard. Outputs in the folder: ``outcomes.parquet``
(``schemas/evaluation-outcomes.schema.json`` plus the predictions' own columns),
``summary.json``, ``report.md`` and ``plots/``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import pyarrow as pa
import pyarrow.parquet as pq

import graspdata.evaluation.predictions as preds
from graspdata.config import EvaluateStageConfig
from graspdata.evaluation.pregrasp import PregraspRule
from graspdata.evaluation.report import (
    PLOTS,
    REPORT,
    SUMMARY,
    methods_table,
    summarize,
    write_report,
)
from graspdata.evaluation.run import (
    OUTCOMES,
    ObjectEvaluation,
    PredictionSet,
    merge_outcomes,
    plan_evaluation,
    run_planned,
)
from graspdata.evaluation.source import ObjectSource, open_source
from graspdata.sim.diversity import entropy_joints
from graspdata.stage import Stage, StageContext, StageLine, StageStatus, StatusContext
from graspdata.trial_params import SimParams
from graspdata.workdir import read_cache_key

log = logging.getLogger(__name__)


@dataclass
class EvaluationReport:
    """An evaluation's results: the per-method summary and where the files are."""

    out_dir: Path
    summary: dict[str, Any]
    tasks: list[ObjectEvaluation] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def outcomes_path(self) -> Path:
        return self.out_dir / OUTCOMES

    @property
    def methods(self) -> list[str]:
        return list(self.summary["methods"])

    def success_rate(self, method: str | None = None) -> float | None:
        """SR of ``method`` (the only one when not given), as a fraction."""
        name = method if method is not None else self.methods[0]
        return self.summary["methods"][name]["success_rate"]

    def table(self) -> str:
        """Seed 000's table for every method (Markdown), as in ``report.md``."""
        return methods_table(self.summary)


def rule_for(settings: EvaluateStageConfig, params: SimParams) -> PregraspRule:
    """The derivation's numbers; the back-off defaults to the trial's approach distance."""
    backoff_m = settings.backoff_m if settings.backoff_m is not None else params.approach_distance_m
    return PregraspRule(backoff_m, settings.open_fraction, settings.squeeze_margin_rad)


def _method_names(settings: EvaluateStageConfig) -> list[tuple[Path, str, bool]]:
    """(file, method name, whether the user named it) of each predictions file."""
    if settings.methods is not None:
        return [
            (Path(p), m, True) for p, m in zip(settings.predictions, settings.methods, strict=True)
        ]
    return [(Path(p), Path(p).stem, False) for p in settings.predictions]


def _refuse_merged_names(tables: list[PredictionSet], settings: EvaluateStageConfig) -> None:
    """Unnamed files called after one file name would be merged into one method unseen
    (``runs/a/preds.parquet``, ``runs/b/preds.parquet``); files with a ``method`` column
    name their own rows."""
    unnamed = [
        (path, table.method)
        for path, table in zip(settings.predictions, tables, strict=True)
        if not table.named and "method" not in table.table.column_names
    ]
    names = [name for _, name in unnamed]
    clash = next((name for name in names if names.count(name) > 1), None)
    if clash is not None:
        files = ", ".join(str(path) for path, name in unnamed if name == clash)
        raise preds.PredictionsError(
            f"{files}: these predictions files would all be called {clash!r}; name each "
            "with --method (or [evaluate] methods) to compare them"
        )


def _inputs(
    settings: EvaluateStageConfig, out_dir: Path, unwritten: Mapping[Path, pa.Table] | None = None
) -> tuple[ObjectSource, list[PredictionSet]]:
    """The source and the predictions, or the ``StageInputError`` that refuses them."""
    preds.refuse_output_inside(settings.predictions, out_dir)
    source = open_source(settings.objects)
    unwritten = unwritten or {}
    tables = [
        PredictionSet(
            preds.checked_table(unwritten[path], path)
            if path in unwritten
            else preds.read_predictions(path),
            name,
            named,
        )
        for path, name, named in _method_names(settings)
    ]
    _refuse_merged_names(tables, settings)
    hand = source.hand()
    for path, table in zip(settings.predictions, tables, strict=True):
        preds.refuse_other_hand(table.table, path, hand.name, hand.joint_names)
        if not table.named:
            preds.refuse_empty_methods(table.table, path)
    if not any(t.table.num_rows for t in tables):
        raise preds.PredictionsError("the predictions hold no rows: nothing to evaluate")
    return source, tables


def check_inputs(
    settings: EvaluateStageConfig, out_dir: Path, unwritten: Mapping[Path, pa.Table] | None = None
) -> None:
    """Refuse bad input before the runner makes ``out_dir`` or writes its config there.

    ``graspdata evaluate`` and ``graspdata.evaluate`` call it first, so rejected input
    leaves no folder and no config of its own beside an earlier run's results;
    ``unwritten`` are tables the API writes into ``out_dir`` only once they are accepted.
    """
    _inputs(settings, out_dir, unwritten)


def run_evaluation(
    settings: EvaluateStageConfig,
    out_dir: Path,
    executor: Any = None,
    show_progress: bool = False,
) -> EvaluationReport:
    """Evaluate ``settings.predictions`` against ``settings.objects`` into ``out_dir``.

    Failed tasks are the report's ``failures`` (the runner's stage line counts them), and
    then no outcomes or summary are written.
    """
    started = time.perf_counter()
    source, tables = _inputs(settings, out_dir)
    rule = rule_for(settings, source.params)
    plan = plan_evaluation(tables, source, out_dir, rule, settings.penetration)
    outcomes_path = Path(out_dir) / OUTCOMES
    if not (outcomes_path.is_file() and read_cache_key(outcomes_path) == plan.key):
        _remove_results(out_dir)  # another run's: never beside this run's config, if stopped
    tasks, failures = run_planned(plan, executor, show_progress)
    if failures:  # the caller reports them; no report of part of the grasps, nor an old one
        _remove_results(out_dir)
        seconds = time.perf_counter() - started
        return EvaluationReport(Path(out_dir), {"methods": {}}, tasks, failures, seconds)
    outcomes = merge_outcomes(plan, out_dir)
    hand = source.hand()
    protocol = {
        "source": source.label,  # not its path: the summary is the same wherever it ran
        "source_kind": source.kind,
        "source_identity": source.identity,
        "hand": hand.name,
        "hand_sha256": hand.model_sha256,
        "params_sha256": source.params.params_hash(),
        "mujoco": mujoco.__version__,
        "pregrasp_rule": rule.describe(),
        "penetration": settings.penetration,
    }
    summary = summarize(
        outcomes,
        source.object_sets,
        hand.finger_names,
        hand.joint_limits_rad,
        protocol,
        entropy_joints(hand),
    )
    write_report(out_dir, summary, outcomes)
    return EvaluationReport(Path(out_dir), summary, tasks, failures, time.perf_counter() - started)


def _remove_results(out_dir: Path) -> None:
    for name in (OUTCOMES, SUMMARY, REPORT, *PLOTS.values()):
        (Path(out_dir) / name).unlink(missing_ok=True)


def _run(ctx: StageContext) -> EvaluationReport:
    assert ctx.config.evaluate is not None
    report = run_evaluation(ctx.config.evaluate, ctx.workdir, ctx.executor, ctx.show_progress)
    for method in report.methods:
        m = report.summary["methods"][method]
        log.info(
            "evaluate %s: %d/%d successes (%s invalid) -> %s",
            method,
            m["n_success"],
            m["n_grasps"],
            m["n_invalid"],
            report.out_dir / REPORT,
        )
    return report


def _line(report: EvaluationReport, seconds: float) -> StageLine:
    n = sum(m["n_grasps"] for m in report.summary["methods"].values())
    rates = ", ".join(
        f"{name} {100 * (m['success_rate'] or 0):.1f} %"
        for name, m in report.summary["methods"].items()
    )
    cached = sum(t.cache_hit for t in report.tasks)
    return StageLine("evaluate", seconds, f"{n} grasps", cached, len(report.failures), rates)


def _status(ctx: StatusContext) -> StageStatus:
    outcomes, summary = ctx.workdir / OUTCOMES, ctx.workdir / SUMMARY
    if not (outcomes.is_file() and summary.is_file()):
        return StageStatus("evaluate", "pending", pending=1, detail="no outcomes yet")
    rows = pq.read_metadata(outcomes).num_rows
    return StageStatus("evaluate", "done", done=1, detail=f"{rows} grasps evaluated")


STAGE = Stage("evaluate", _run, _line, _status)
