"""The filter, split and release stages as ``graspdata run`` and the CLI call them.

``filter`` and ``split`` write their decisions into ``WORKDIR/dataset/`` so they can be
inspected and tuned before publishing, and record the settings that made them in
``WORKDIR/dataset/settings.json``. ``release`` publishes exactly those decisions: the
stand-alone commands start from the recorded settings, and a release whose config asks
for other filter or split settings than the recorded ones is refused with both named,
instead of publishing a dataset the user was never shown. The release recomputes the
decisions from the trials and those settings (deterministic, see
``graspdata.release.plan``) and publishes ``RELEASES/<name>/<version>``.
"""

from __future__ import annotations

import json
import logging
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from graspdata.atomic import atomic_path, sha256_file, sha256_json, write_json_atomic
from graspdata.config import PipelineConfig, load_config, parse_config
from graspdata.release.filter import FilterResult
from graspdata.release.inputs import (
    DATASET_STAGE_VERSION,
    dataset_inputs,
    dataset_stage_key,
    table_key,
    with_key,
)
from graspdata.release.layout import (
    DEFAULT_DATA_CARDS_DIR,
    DEFAULT_RELEASES_DIR,
    FORMAT_VERSION,
    MANIFEST,
    OBJECTS_SCHEMA,
    SPLITS,
    release_dir,
)
from graspdata.release.plan import (
    PlanError,
    check_version,
    decision_row,
    effective_config,
    object_decisions,
    plan_release,
    split_settings,
)
from graspdata.release.publish import publication_state
from graspdata.release.split import split_table
from graspdata.release.trials import read_trial_params, read_trials
from graspdata.release.writer import (
    LABEL_AUDIT_NAME,
    ReleaseExistsError,
    ReleaseSummary,
    write_release,
)
from graspdata.resources import pipeline_path
from graspdata.schemas import arrow_schema
from graspdata.stage import (
    Stage,
    StageContext,
    StageLine,
    StageStatus,
    StatusContext,
    parquet_rows,
)
from graspdata.workdir import RESOLVED_CONFIG, dataset_dir, trial_path, trials_dir

log = logging.getLogger(__name__)

FILTER_TABLE = "objects.parquet"
SPLITS_TABLE = "splits.parquet"
SPLITS_SCHEMA = "splits"
SETTINGS_FILE = "settings.json"
PUBLISHED_FILE = "published.json"  # what release this workdir published, from what inputs
FILTER_SPLIT = ("filter", "split")  # the sections settings.json records


def load_stage_config(workdir: Path, config: Path | None = None) -> PipelineConfig:
    """The config a stand-alone ``filter``/``split``/``release`` command uses.

    ``config`` (a TOML file or a shipped pipeline name) if given. Otherwise the workdir's
    ``pipeline.resolved.json`` from the last ``graspdata run`` (else the defaults under
    the pipeline name ``graspdata``), with the ``[filter]`` and ``[split]`` settings that
    the last ``filter`` or ``split`` of this workdir recorded: so ``graspdata split
    --ratios 8:1:1`` followed by ``graspdata release`` publishes the 8:1:1 split.
    """
    if config is not None:
        path = config if config.exists() or config.suffix else pipeline_path(str(config))
        return effective_config(load_config(path))
    resolved = Path(workdir) / RESOLVED_CONFIG
    if resolved.is_file():
        data = json.loads(resolved.read_text())
        origin = str(resolved)
    else:
        data = {"pipeline": {"name": "graspdata", "stages": ["release"]}, "release": {}}
        origin = "defaults"
    return with_recorded_settings(workdir, parse_config(data, origin=origin))


def with_recorded_settings(workdir: Path, config: PipelineConfig) -> PipelineConfig:
    """``config`` with the ``[filter]``/``[split]`` the workdir's last filter/split used."""
    recorded = read_recorded_settings(workdir)
    if recorded is None or dataset_settings(config) == {k: recorded[k] for k in FILTER_SPLIT}:
        # the config decides the same: keep its own sections (a seed left to the pipeline
        # seed stays so), so the release is byte-identical to the one graspdata run makes
        return effective_config(config)
    data = {**config.resolved(), "filter": recorded["filter"], "split": recorded["split"]}
    return effective_config(parse_config(data, origin=str(settings_path(workdir))))


def settings_path(workdir: Path) -> Path:
    """``WORKDIR/dataset/settings.json``: the filter and split settings last applied."""
    return dataset_dir(workdir) / SETTINGS_FILE


def dataset_settings(config: PipelineConfig) -> dict[str, Any]:
    """The ``[filter]`` and ``[split]`` sections that decide a dataset (seed resolved)."""
    config = effective_config(config)
    assert config.filter is not None and config.split is not None
    split = config.split.model_dump(mode="json")
    split["seed"] = split_settings(config).seed
    return {"filter": config.filter.model_dump(mode="json"), "split": split}


def read_recorded_settings(workdir: Path) -> dict[str, Any] | None:
    """The settings the last ``filter``/``split`` recorded in the workdir, or None."""
    path = settings_path(workdir)
    if not path.is_file():
        return None
    try:
        recorded = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise PlanError(f"{path}: not valid JSON ({error}); rerun graspdata filter") from None
    if not isinstance(recorded, dict) or not {"filter", "split"} <= set(recorded):
        raise PlanError(f"{path}: needs 'filter' and 'split'; rerun graspdata filter")
    return recorded


def _record_settings(workdir: Path, config: PipelineConfig, stage: str) -> None:
    settings = {**dataset_settings(config), "recorded_by": stage}
    if read_recorded_settings(workdir) != settings:
        write_json_atomic(settings_path(workdir), settings)


def _describe(settings: dict[str, Any]) -> str:
    """``min_successes 1, min_yield 0; ratios 8:1:1, seed 3, successes only``."""
    filters, split = settings["filter"], settings["split"]
    ratios = ":".join(f"{split['ratios'][k]:g}" for k in SPLITS)
    failures = "with failures" if split["include_failures"] else "successes only"
    thresholds = ", ".join(f"{key} {value:g}" for key, value in sorted(filters.items()))
    return f"{thresholds}; ratios {ratios}, seed {split['seed']}, {failures}"


def check_recorded_settings(workdir: Path, config: PipelineConfig) -> None:
    """Refuse to release other filter/split settings than the workdir's recorded ones."""
    recorded = read_recorded_settings(workdir)
    if recorded is None:
        return
    wanted = dataset_settings(config)
    decided = {key: recorded[key] for key in FILTER_SPLIT}
    if decided != wanted:
        by = recorded.get("recorded_by", "filter/split")
        raise PlanError(
            f"{settings_path(workdir)}: graspdata {by} decided this dataset with "
            f"{_describe(decided)}, but the release config says {_describe(wanted)}; "
            "release without --config to publish the recorded decisions, or rerun "
            "graspdata filter and split with this config"
        )


def run_filter_stage(workdir: Path, config: PipelineConfig) -> FilterResult:
    """Decide every object; write ``WORKDIR/dataset/objects.parquet`` (release-objects)."""
    records, result = object_decisions(workdir, config)
    _record_settings(workdir, config, "filter")
    _write_filter_table(workdir, config, records, result)
    return result


def _write_filter_table(
    workdir: Path, config: PipelineConfig, records: list[dict[str, Any]], result: FilterResult
) -> None:
    """Write the filter table unless its key is current.

    Both stages call it: the table carries each kept object's split sizes, so a new split
    rule (``graspdata split --ratios``) changes it as much as a new filter does.
    """
    settings = split_settings(config)
    key = dataset_stage_key(workdir, config, settings, "filter")
    target = dataset_dir(workdir) / FILTER_TABLE
    if table_key(target) == key:  # same inputs and settings: the table is up to date
        return
    rows = [decision_row(r, d, settings) for r, d in zip(records, result.decisions, strict=True)]
    with atomic_path(target) as tmp:
        table = pa.Table.from_pylist(rows, schema=arrow_schema(OBJECTS_SCHEMA))
        pq.write_table(with_key(table, key), tmp, compression="zstd")


@dataclass(frozen=True)
class SplitSummary:
    """Grasps per split over all kept objects, and the table written."""

    per_split: dict[str, int]
    objects: int
    table: Path


def run_split_stage(workdir: Path, config: PipelineConfig) -> SplitSummary:
    """Assign every released grasp of the kept objects; write ``dataset/splits.parquet``.

    The filter table's split sizes follow the new rule too (rewritten only if it changed).
    """
    records, result = object_decisions(workdir, config)
    settings = split_settings(config)
    key = dataset_stage_key(workdir, config, settings, "split")
    target = dataset_dir(workdir) / SPLITS_TABLE
    _record_settings(workdir, config, "split")
    _write_filter_table(workdir, config, records, result)
    if table_key(target) == key:  # up to date: skip reading every trial row again
        table = pq.read_table(target, columns=["split"])
    else:
        digest = read_trial_params(workdir)["params_sha256"]
        schema = arrow_schema(SPLITS_SCHEMA)
        tables = []
        for object_id in result.kept_ids:
            trials = read_trials(trial_path(workdir, object_id), object_id, digest)
            split = split_table(trials, object_id, settings)
            tables.append(split.select(schema.names).cast(schema))
        table = pa.concat_tables(tables) if tables else schema.empty_table()
        with atomic_path(target) as tmp:
            pq.write_table(with_key(table, key), tmp, compression="zstd")
    counts = Counter(table.column("split").to_pylist())
    return SplitSummary({s: counts.get(s, 0) for s in SPLITS}, len(result.kept_ids), target)


def run_release_stage(
    workdir: Path,
    config: PipelineConfig,
    releases_dir: Path = DEFAULT_RELEASES_DIR,
    data_cards_dir: Path | None = DEFAULT_DATA_CARDS_DIR,
    force_version: str | None = None,
    verify: bool = True,
) -> ReleaseSummary:
    """Plan and publish the release of ``workdir``.

    A published version is immutable: when the configured version exists the stage
    fails, unless ``force_version`` names a new version to publish under instead.
    ``force_version`` never overwrites anything: it must not exist either.
    """
    start = time.perf_counter()
    config = effective_config(config)
    if force_version is not None:
        check_version(force_version)
        name = (config.release and config.release.name) or config.pipeline.name
        forced = Path(releases_dir) / name / force_version
        if forced.exists():
            raise ReleaseExistsError(
                f"{forced}: --force must name a new version; {force_version} is published"
            )
    check_recorded_settings(workdir, config)
    plan = plan_release(workdir, config, version=force_version)
    inputs_sha256 = release_inputs_key(workdir, config)  # what the plan was made from
    planned = time.perf_counter()
    summary = write_release(plan, releases_dir, data_cards_dir, verify=verify)
    _record_publication(workdir, plan.name, plan.version, summary, inputs_sha256)
    summary.seconds = {"plan": planned - start, "write": time.perf_counter() - planned}
    return summary


def release_inputs_key(workdir: Path, config: PipelineConfig) -> str:
    """What a release of ``workdir`` is built from, by the keys the stages wrote.

    The objects' and trials' keys, the trial params and label audit, the filter and split
    settings, the config sections the manifest records and the release format, but not the
    release's name or version: a release published under ``--force`` compares with the
    configured one. Keys, not bytes: status computes it too.
    """
    config = effective_config(config)
    sections = config.resolved_for("release")
    release = {k: v for k, v in sections.get("release", {}).items() if k not in ("name", "version")}
    audit = trials_dir(workdir) / LABEL_AUDIT_NAME
    return sha256_json(
        {
            "versions": [FORMAT_VERSION, DATASET_STAGE_VERSION],  # what the code makes of them
            "inputs": dataset_inputs(workdir),
            "label_audit": sha256_file(audit) if audit.is_file() else None,
            "config": {**sections, "release": release, **dataset_settings(config)},
        }
    )


def published_path(workdir: Path) -> Path:
    """``WORKDIR/dataset/published.json``: the releases this workdir published."""
    return dataset_dir(workdir) / PUBLISHED_FILE


def read_publications(workdir: Path) -> dict[str, Any]:
    """``{"last": "<name>/<version>", "releases": {"<name>/<version>": {...}}}``.

    Each release's ``content_sha256`` (its manifest's) and ``inputs_sha256``
    (``release_inputs_key`` when it was published); empty when none is recorded or the
    file is unreadable (status then vouches for no release).
    """
    try:
        data = json.loads(published_path(workdir).read_text())
    except (OSError, json.JSONDecodeError):
        data = None
    if not isinstance(data, dict) or not isinstance(data.get("releases"), dict):
        return {"last": None, "releases": {}}
    return data


def _record_publication(
    workdir: Path, name: str, version: str, summary: ReleaseSummary, inputs_sha256: str
) -> None:
    """Note what was published from which inputs (also an identical republish: it is the
    release the present inputs make), so that status can tell a current release."""
    data = read_publications(workdir)
    label = f"{name}/{version}"
    data["releases"][label] = {
        "path": str(Path(summary.path).resolve()),
        "content_sha256": summary.content_sha256,
        "inputs_sha256": inputs_sha256,
    }
    data["last"] = label
    write_json_atomic(published_path(workdir), data)


def _run_filter(ctx: StageContext) -> FilterResult:
    result = run_filter_stage(ctx.workdir, ctx.config)
    for line in result.report_lines():
        log.info("filter: %s", line)
    return result


def _run_split(ctx: StageContext) -> SplitSummary:
    summary = run_split_stage(ctx.workdir, ctx.config)
    log.info("split: %s -> %s", summary.per_split, summary.table)
    return summary


def _run_release(ctx: StageContext) -> ReleaseSummary:
    summary = run_release_stage(
        ctx.workdir,
        ctx.config,
        ctx.releases_dir,
        ctx.data_cards_dir,
        force_version=ctx.options.get("force_version"),
    )
    return summary


def _filter_line(result: FilterResult, seconds: float) -> StageLine:
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(result.reason_counts.items()) if v)
    total = len(result.decisions)
    return StageLine(
        "filter",
        seconds,
        f"{len(result.kept_ids)}/{total} objects kept",
        detail=f"dropped: {reasons}" if reasons else "",
    )


def _split_line(summary: SplitSummary, seconds: float) -> StageLine:
    per_split = "/".join(str(v) for v in summary.per_split.values())
    return StageLine(
        "split",
        seconds,
        f"{sum(summary.per_split.values())} grasps",
        detail=f"train/val/test {per_split}",
    )


def _release_line(release: ReleaseSummary, seconds: float) -> StageLine:
    state = publication_state(release.already_published)
    return StageLine(
        "release",
        seconds,
        f"{release.counts['grasps_total']} grasps",
        detail=f"{state}: {release.path} (sha256 {release.content_sha256[:12]})",
        facts={
            "release_path": str(Path(release.path).resolve()),
            "content_sha256": release.content_sha256,
            "already_published": release.already_published,
        },
    )


def _dataset_status(ctx: StatusContext, stage: str) -> StageStatus:
    config = with_recorded_settings(ctx.workdir, ctx.config)
    path = dataset_dir(ctx.workdir) / (FILTER_TABLE if stage == "filter" else SPLITS_TABLE)
    if not path.is_file():
        return StageStatus(stage, "pending", pending=1, detail=f"no {path.name} yet")
    key = dataset_stage_key(ctx.workdir, config, split_settings(config), stage)
    if table_key(path) != key:
        return StageStatus(stage, "stale", stale=1, detail=f"{path.name} predates its inputs")
    if stage == "filter":
        kept = pq.read_table(path, columns=["kept"]).column("kept").to_pylist()
        return StageStatus(stage, "done", 1, detail=f"kept {sum(kept)} of {len(kept)} objects")
    return StageStatus(stage, "done", 1, detail=f"{parquet_rows(path)} grasps assigned")


def _release_status(ctx: StatusContext) -> StageStatus:
    """Done only when the configured version is published and is the release this workdir
    published from its present inputs; stale when the workdir changed since, or the
    folder holds another release. A different version published last is named."""
    config = with_recorded_settings(ctx.workdir, ctx.config)
    release = config.release
    assert release is not None
    name = release.name or config.pipeline.name
    target = release_dir(ctx.releases_dir, name, release.version)
    logged = ctx.run.release_path  # where a run published it, if this name and version
    if logged is not None and Path(logged).parts[-2:] == (name, release.version):
        target = Path(logged)
    published = read_publications(ctx.workdir)
    current = release_inputs_key(ctx.workdir, config)
    label = f"{name}/{release.version}"
    last = _last_published(published, label, current)
    manifest = Path(target) / MANIFEST
    if not manifest.is_file():
        return StageStatus("release", "pending", pending=1, detail=f"{target} not published{last}")
    content = sha256_file(manifest)
    record = published["releases"].get(label)
    if not isinstance(record, dict) or record.get("content_sha256") != content:
        why = "is not the release" if isinstance(record, dict) else "is not recorded as one"
        detail = (
            f"{target} (sha256 {content[:12]}) {why} this workdir published{last}; "
            "a rerun builds it and compares: identical content is confirmed"
        )
        return StageStatus("release", "stale", stale=1, detail=detail)
    if record.get("inputs_sha256") != current:
        detail = (
            f"{target} was published from an earlier state of this workdir (objects, "
            f"trials or settings changed since){last}"
        )
        return StageStatus("release", "stale", stale=1, detail=detail)
    detail = f"published {target} (sha256 {content[:12]}){last}"
    return StageStatus("release", "done", 1, detail=detail)


def _last_published(published: dict[str, Any], configured: str, current: str) -> str:
    """``; last published <name> <version> (...) from the present state`` (or from other
    inputs or settings) when the release this workdir published last is not the
    configured one, else ''."""
    last = published.get("last")
    record = published["releases"].get(last) if isinstance(last, str) else None
    if last == configured or not isinstance(record, dict):
        return ""
    state = (
        "the present state"
        if record.get("inputs_sha256") == current
        # an earlier state, or a command's own config (graspdata release -c other.toml)
        else "other inputs or settings than the run's config has now"
    )
    name, _, version = last.rpartition("/")
    return f"; last published {name} {version} ({record.get('path')}) from {state}"


FILTER = Stage(
    "filter", _run_filter, _filter_line, lambda ctx: _dataset_status(ctx, "filter"), spinner=True
)
SPLIT = Stage(
    "split", _run_split, _split_line, lambda ctx: _dataset_status(ctx, "split"), spinner=True
)
RELEASE = Stage("release", _run_release, _release_line, _release_status, spinner=True)
