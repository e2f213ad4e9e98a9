"""The grasp release kind's content checks (run by :mod:`graspdata.checks.runner`).

The runner has already checked the manifest, its paths and the listed files. The
content checks here read the typed manifest
(:class:`graspdata.release.manifest_model.GraspManifest`); when the manifest breaks its
model they are skipped, since every one of them compares data with the manifest. They
run in dependency order, each guarded, so one broken table does not hide the others'
problems; a check that meets input it cannot parse reports that, naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.checks import assets, card_figures, grasps
from graspdata.checks.card_figures import Stated
from graspdata.checks.columns import arrow_schema_problems
from graspdata.checks.report import CheckReport
from graspdata.config import ExperienceOrderConfig, FilterStageConfig, SimulateStageConfig
from graspdata.release import layout
from graspdata.release.file_kinds import grasp_release_files
from graspdata.release.filter import decide
from graspdata.release.kinds import ReleaseKind
from graspdata.release.manifest_model import (
    READABLE_MAJORS,
    GraspManifest,
    LabelAudit,
    parse_grasp_manifest,
)
from graspdata.release.order import OrderError, experience_order, order_rule
from graspdata.release.trials import TrialCounts, trial_params_problems
from graspdata.schemas import format_at_least, table_problems
from graspdata.trial_params import SimParams, settings_differences, sim_params_from_json

# Since 3.1.0 the label audit carries its hold test (graspdata.release.layout).
HOLD_AUDIT_SINCE = "3.1.0"

CONTENT_CHECKS: tuple[tuple[str, str], ...] = (
    ("table-schemas", "objects.parquet and grasps/part-*.parquet obey their schemas"),
    (
        "outcomes",
        "success, failure_reason and the measured columns agree (drifts, contacts, "
        "penetration by the trial's rules)",
    ),
    (
        "counts",
        "object and grasp counts equal the manifest and objects.parquet (per object: released "
        "successes and failures, cloud points)",
    ),
    (
        "filter-rule",
        "each object is kept or dropped (and why) by the manifest's filter on its status and "
        "counts; yield = n_success / n_candidates",
    ),
    ("split-ratios", "per-object split sizes follow the largest-remainder rule"),
    ("split-rule", "each grasp is in the split the seeded split rule gives it"),
    (
        "split-unique",
        "no grasp appears twice (by id or by candidate values), in particular not in two splits",
    ),
    ("grasp-objects", "every grasp's object is in objects.parquet and kept"),
    (
        "manifest-config",
        "the manifest's name, version, filter, order rule and trial_params.json are those its "
        "pipeline_config gives",
    ),
    (
        "label-audit",
        "the label audit's sample sizes are min(audit_trials, the objects' trials and "
        "successes), its counts lie within them, its fractions are their ratios, its "
        "timesteps and seed the trials' and the pipeline's",
    ),
    (
        "experience-order",
        "the experience order is exactly the kept objects, indexed 0..n-1, in the order its "
        "rule gives",
    ),
    ("grasp-order", "grasps sorted by experience, split, candidate; row group per object, split"),
    ("quaternions", "wrist quaternions have unit norm"),
    ("joint-limits", "joint angles have the hand's length and lie inside its limits"),
    ("joint-couplings", "coupled joints follow their leaders (the hand's joint equalities)"),
    ("finite-values", "no NaN or Inf in the tables and clouds"),
    ("hand", "grasps name the manifest's hand, fingers, MuJoCo and trial parameters"),
    ("clouds", "clouds.zarr: Zarr v3, exactly the layout's arrays, shapes, chunks, object rows"),
    ("assets", "meshes, hulls, MJCFs and the hand model needed to re-simulate"),
    ("data-card", "data_card.md has front matter, the datasheet sections and its plots"),
    card_figures.CHECK,
)


# Checks that run file by file on the grasp parts (the others join all parts).
_PER_PART_CHECKS = (
    "outcomes",
    "quaternions",
    "joint-limits",
    "joint-couplings",
    "finite-values",
    "hand",
)


def _read_objects(
    root: Path, report: CheckReport, format_version: str
) -> dict[str, dict[str, Any]] | None:
    """objects.parquet rows by object_id, in file order; None when unusable."""
    path = root / layout.OBJECTS_TABLE
    if not path.is_file():
        return None
    table = pq.read_table(path)
    columns = arrow_schema_problems(table.schema, layout.OBJECTS_SCHEMA, format_version)
    problems = columns or table_problems(
        table, layout.OBJECTS_SCHEMA, format_version=format_version
    )
    for problem in problems:
        report.add("table-schemas", layout.OBJECTS_TABLE, problem)
    if columns:
        return None
    return {row["object_id"]: row for row in table.to_pylist()}


def _check_experience_order(
    manifest: GraspManifest, objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    order = manifest.experience_order
    file = layout.OBJECTS_TABLE
    kept = [oid for oid, row in objects.items() if row["kept"]]
    for oid in sorted(set(kept) - set(order)):
        report.add("experience-order", file, "kept but not in the experience order", oid)
    for oid in sorted(set(order) - set(kept)):
        reason = "not in objects.parquet" if oid not in objects else "dropped"
        report.add(
            "experience-order", "manifest.json", f"in the experience order but {reason}", oid
        )
    for oid, row in objects.items():
        index = row["experience_index"]
        if row["kept"] and (index is None or index >= len(order) or order[index] != oid):
            where = "missing" if index is None else index
            message = f"experience_index {where}, manifest experience_order says "
            message += str(order.index(oid)) if oid in order else "nothing"
            report.add("experience-order", file, message, oid)
        elif not row["kept"] and index is not None:
            report.add("experience-order", file, "dropped object has an experience_index", oid)
    if list(objects)[: len(kept)] != order:
        report.add(
            "experience-order", file, "rows do not start with the kept objects in experience order"
        )


def _check_manifest_config(manifest: GraspManifest, report: CheckReport) -> None:
    """What the writer derives from ``pipeline_config`` (``plan_release``): the name
    (``release.name``, else the pipeline's), the version, the filter and the effective order
    rule (:func:`graspdata.release.order.order_rule`). Sections a config lacks are skipped."""
    config = manifest.pipeline_config
    release = config.get("release")
    pipeline = config.get("pipeline") if isinstance(config.get("pipeline"), dict) else {}
    where = "manifest.json"
    if isinstance(release, dict):
        name = release.get("name") or pipeline.get("name")
        claims = (
            ("name", manifest.name, name),
            ("version", manifest.version, release.get("version")),
        )
        for key, value, expected in claims:
            if expected is not None and value != expected:
                message = f"{key} {value!r}, pipeline_config gives {expected!r}"
                report.add("manifest-config", where, message)
        if isinstance(release.get("order"), dict):
            ordering = ExperienceOrderConfig.model_validate(release["order"])
            expected_rule = order_rule(ordering, pipeline.get("seed"))
            if manifest.order.model_dump() != expected_rule:
                message = (
                    f"order {manifest.order.model_dump()}, pipeline_config.release.order "
                    f"(pipeline seed {pipeline.get('seed')}) gives {expected_rule}"
                )
                report.add("manifest-config", where, message)
    if isinstance(config.get("filter"), dict):
        expected_filter = FilterStageConfig.model_validate(config["filter"]).model_dump(mode="json")
        if manifest.filter.model_dump() != expected_filter:
            message = f"filter {manifest.filter.model_dump()}, pipeline_config.filter gives "
            report.add("manifest-config", where, message + str(expected_filter))


def _check_simulate_config(root: Path, manifest: GraspManifest, report: CheckReport) -> None:
    """The trial settings shipped (``trial_params.json``) are the ones the recorded
    ``simulate`` section gives: its ``params`` applied to the ``SimParams`` defaults, as
    ``SimulateStageConfig.sim_params`` did when the trials ran. A config without a simulate
    section (format 2.x), or one this version cannot parse, is not compared."""
    section = manifest.pipeline_config.get("simulate")
    if not isinstance(section, dict):
        return
    try:
        config = SimulateStageConfig.model_validate(section)
        payload = json.loads((root / manifest.simulation.trial_params).read_text())
    except (ValueError, OSError):
        return  # an unreadable file is reported by the hand check
    stored = payload.get("params") if isinstance(payload, dict) else None
    for problem in settings_differences(config.sim_params(), stored, config.params):
        message = f"params.{problem}: not what pipeline_config.simulate.params gives"
        report.add("manifest-config", manifest.simulation.trial_params, message)


def _check_order_rule(
    manifest: GraspManifest, objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    """The experience order is the one its rule gives (``experience_order``, the writer's
    code): a ``sorted`` rule on the kept objects' column, a ``listed`` rule with the config's
    ``object_ids``. The object table's own order (``listed`` without ids, and what
    ``shuffle`` permutes) is not part of a release, so those orders are not recomputed."""
    rule, order = manifest.order, list(manifest.experience_order)
    release = manifest.pipeline_config.get("release")
    ids = release.get("order", {}).get("object_ids") if isinstance(release, dict) else None
    if not (rule.mode == "sorted" or (rule.mode == "listed" and ids)):
        return
    if set(order) != {oid for oid, row in objects.items() if row["kept"]}:
        return  # reported by _check_experience_order
    config = ExperienceOrderConfig(
        mode=rule.mode,
        column=rule.column,
        descending=rule.descending,
        object_ids=ids if rule.mode == "listed" else None,
    )
    try:
        expected = experience_order([objects[oid] for oid in order], config, 0)
    except OrderError as error:
        report.add("experience-order", "manifest.json", f"the order rule does not apply: {error}")
        return
    if expected != order:
        first = next(i for i, (a, b) in enumerate(zip(order, expected, strict=True)) if a != b)
        what = (
            f"sorted by {rule.column}{' descending' if rule.descending else ''}"
            if rule.mode == "sorted"
            else "listed by pipeline_config.release.order.object_ids"
        )
        message = (
            f"experience_order is not {what} (manifest order): position {first} holds "
            f"{order[first]}, the rule puts {expected[first]} there"
        )
        report.add("experience-order", "manifest.json", message, order[first])


def _check_part(
    root: Path,
    part: str,
    index: int,
    manifest: GraspManifest,
    keys: grasps.GraspKeys,
    limits: tuple[SimParams, dict[str, float]] | None,
    report: CheckReport,
) -> bool:
    """Every per-file check of one part; False when its schema is too broken to go on."""
    pf = pq.ParquetFile(root / part)
    if not grasps.check_part_schema(pf, part, report):
        return False
    table = pf.read()
    grasps.check_rules(table, part, report)
    grasps.check_outcomes(table, part, manifest.split.include_failures, report)
    if limits is not None:
        grasps.check_measurements(table, part, *limits, report)
    grasps.check_quaternions(table, part, report)
    grasps.check_joints(table, part, manifest.hand, report)
    grasps.check_finite(table, part, report)
    grasps.check_hand_columns(table, part, manifest, report)
    keys.add(table, index, grasps.row_group_of_rows(pf))
    return True


def _check_grasp_parts(
    root: Path,
    manifest: GraspManifest,
    objects: dict[str, dict[str, Any]] | None,
    report: CheckReport,
) -> None:
    parts = list(manifest.layout.grasps)
    on_disk = sorted(p.relative_to(root).as_posix() for p in (root / layout.GRASPS_DIR).glob("*"))
    for extra in sorted(set(on_disk) - set(parts)):
        report.add("counts", extra, "grasp file not in manifest layout.grasps")
    keys = grasps.GraspKeys()
    limits = _outcome_limits(root, manifest, objects)
    readable = True
    for index, part in enumerate(parts):
        checked = False
        if (root / part).is_file():
            with report.guard("table-schemas", part):
                checked = _check_part(root, part, index, manifest, keys, limits, report)
        if not checked:
            for check in _PER_PART_CHECKS:
                report.skip(check, f"{part} is missing or unreadable")
        readable = readable and checked
    if not readable:
        for check in ("counts", "split-ratios", "split-rule", "grasp-order"):
            report.skip(check, "a grasp part file is missing or unreadable")
    key_table = keys.table()
    with report.guard("split-unique", layout.GRASPS_DIR):
        grasps.check_unique(key_table, parts, report)
    if objects is None:
        for check in ("counts", "split-ratios", "split-rule", "grasp-objects", "grasp-order"):
            report.skip(check, "objects.parquet is missing or unreadable")
        return
    with report.guard("grasp-objects", layout.GRASPS_DIR):
        grasps.check_objects_kept(key_table, objects, parts, report)
    if readable:
        with report.guard("counts", layout.GRASPS_DIR):
            grasps.check_counts_and_splits(key_table, objects, manifest, report)
        with report.guard("split-rule", layout.GRASPS_DIR):
            grasps.check_split_rule(key_table, manifest, parts, report)
        with report.guard("grasp-order", layout.GRASPS_DIR):
            grasps.check_order(key_table, objects, parts, report)


def _outcome_limits(
    root: Path, manifest: GraspManifest, objects: dict[str, dict[str, Any]] | None
) -> tuple[SimParams, dict[str, float]] | None:
    """The trial's thresholds (the release's trial_params.json) and each object's half
    largest extent; None when they cannot be read (the hand check reports the file)."""
    try:
        payload = json.loads((root / manifest.simulation.trial_params).read_text())
        params = sim_params_from_json(json.dumps(payload["params"]))
    except Exception:  # noqa: BLE001 - an unreadable file is reported by the hand check
        return None
    half = {}
    for object_id, record in (objects or {}).items():
        extents = record.get("extents_m") or []
        if extents and all(isinstance(e, int | float) for e in extents):
            half[object_id] = 0.5 * max(extents)
    return params, half


def _check_object_counts(
    manifest: GraspManifest, objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    counts = manifest.counts.model_dump()
    kept = sum(1 for r in objects.values() if r["kept"])
    actual = {"objects_total": len(objects), "objects_kept": kept}
    actual["objects_dropped"] = len(objects) - kept
    for key, value in actual.items():
        if counts[key] != value:
            report.add(
                "counts",
                "manifest.json",
                f"counts.{key} = {counts[key]}, objects.parquet has {value}",
            )
    for reason, number in counts["drop_reasons"].items():
        found = sum(1 for r in objects.values() if r["drop_reason"] == reason)
        if found != number:
            message = f"counts.drop_reasons.{reason} = {number}, objects.parquet has {found}"
            report.add("counts", "manifest.json", message)


# yield is stored as float64 n_success / n_candidates
YIELD_TOLERANCE = 1e-9


def _check_filter_rule(
    manifest: GraspManifest, objects: dict[str, dict[str, Any]], report: CheckReport
) -> None:
    """Every object's verdict is the filter's (:func:`graspdata.release.filter.decide`, the
    filter stage's rule, with the manifest's thresholds) on its status and counts."""
    config = FilterStageConfig(**manifest.filter.model_dump())
    file = layout.OBJECTS_TABLE
    points = manifest.counts.points_per_cloud
    for object_id, row in objects.items():
        n_candidates, n_success = row["n_candidates"], row["n_success"]
        if n_success > n_candidates:
            message = f"n_success {n_success} > n_candidates {n_candidates}"
            report.add("filter-rule", file, message, object_id)
        decision = decide(row, TrialCounts(n_candidates, n_success), config)
        if (row["kept"], row["drop_reason"]) != (decision.kept, decision.drop_reason):
            verdict = "kept" if row["kept"] else f"dropped ({row['drop_reason']})"
            rule = "keeps it" if decision.kept else f"drops it ({decision.drop_reason})"
            message = (
                f"{verdict}, but the filter (min_successes {config.min_successes}, min_yield "
                f"{config.min_yield:g}) on status {row['status']!r}, {n_success} successes of "
                f"{n_candidates} candidates {rule}"
            )
            report.add("filter-rule", file, message, object_id)
        expected, found = decision.yield_fraction, row["yield"]
        if (expected is None) != (found is None) or (
            expected is not None and abs(found - expected) > YIELD_TOLERANCE
        ):
            message = f"yield {found}, n_success / n_candidates = {n_success}/{n_candidates}"
            report.add("filter-rule", file, message, object_id)
        if row["kept"] and row["n_points"] != points:
            message = f"n_points {row['n_points']}, the clouds hold {points} points per object"
            report.add("counts", file, message, object_id)


# the audit's fractions are float64 ratios of its counts
FRACTION_TOLERANCE = 1e-9


def _check_label_audit(
    root: Path,
    manifest: GraspManifest,
    objects: dict[str, dict[str, Any]] | None,
    report: CheckReport,
) -> None:
    """``simulation.label_audit`` agrees with itself and with the release, as the simulate
    stage computes it (``run_label_audit``): ``min(audit_trials, trials)`` trials sampled
    with the pipeline seed, re-run at half the timestep (``audit_params``), full-label
    agreement within success agreement, each fraction its count over ``n_trials``; the hold
    test on at most ``audit_trials`` successes, its fractions its counts over ``n_grasps``.

    The sample sizes are exact where the recorded config gives ``simulate.audit_trials``:
    ``select_for_audit`` draws ``min(audit_trials, len(ids))`` of the ids of every trial of
    the objects the audit reads (``audited_object_ids``: those not rejected, with trials),
    and the hold test as many of their successes. The release holds each object's count of
    both (``n_candidates``, ``n_success`` in ``objects.parquet``, kept and dropped objects
    alike, unreleased failures included), and with a ``simulate`` section the writer
    publishes an audit only of exactly these trials (``audit_key``), so ``n_trials`` is
    ``min(audit_trials, Σ n_candidates)`` and ``hold.n_grasps`` ``min(audit_trials,
    Σ n_success)`` over the objects not rejected. Which trials were drawn is not checked:
    the ids come from trials the release may not hold (unreleased failures), and their
    labels at half the timestep need a re-simulation. Without ``audit_trials`` (a
    release-only config, whose writer takes the workdir's audit as it is) only the bounds
    by the objects' trials and successes hold. A label audit of format 3.0 has no ``hold``;
    from ``HOLD_AUDIT_SINCE`` on, one the simulate stage wrote always has it."""
    audit = manifest.simulation.label_audit
    if audit is None:
        return
    problems: list[str] = []

    def ratio(name: str, value: float | None, count: int | None, total: int, of: str) -> None:
        if value is not None and count is not None and total:
            if abs(value - count / total) > FRACTION_TOLERANCE:
                problems.append(f"{name} {value:g}, but {count}/{total} {of} = {count / total:g}")

    n = audit.n_trials
    for name in ("n_success_agree", "n_label_agree"):
        if (getattr(audit, name) or 0) > n:
            problems.append(f"{name} {getattr(audit, name)} > n_trials {n}")
    if (audit.n_label_agree or 0) > (
        audit.n_success_agree if audit.n_success_agree is not None else n
    ):
        problems.append(
            f"n_label_agree {audit.n_label_agree} > n_success_agree {audit.n_success_agree} "
            "(a whole label that agrees has its success flag agree)"
        )
    ratio("agreement_fraction", audit.agreement_fraction, audit.n_label_agree, n, "n_trials")
    ratio(
        "success_agreement_fraction",
        audit.success_agreement_fraction,
        audit.n_success_agree,
        n,
        "n_trials",
    )
    simulate = manifest.pipeline_config.get("simulate")
    audit_trials = simulate.get("audit_trials") if isinstance(simulate, dict) else None
    sampled = [("n_trials", n)] + ([("hold.n_grasps", audit.hold.n_grasps)] if audit.hold else [])
    if isinstance(audit_trials, int):
        if audit.hold is None and format_at_least(manifest.format_version, HOLD_AUDIT_SINCE):
            problems.append(
                f"no hold audit: the simulate stage writes one with every label audit "
                f"since format {HOLD_AUDIT_SINCE}"
            )
        for name, count in sampled:
            if count > audit_trials:
                problems.append(
                    f"{name} {count} > pipeline_config.simulate.audit_trials {audit_trials}"
                )
        pipeline = manifest.pipeline_config.get("pipeline")
        seed = pipeline.get("seed") if isinstance(pipeline, dict) else None
        if audit.seed is not None and isinstance(seed, int) and audit.seed != seed:
            problems.append(f"seed {audit.seed}, the pipeline seed (the audit's) is {seed}")
    if objects is not None:
        trials = sum(row["n_candidates"] or 0 for row in objects.values())
        successes = sum(row["n_success"] or 0 for row in objects.values())
        if n > trials:
            problems.append(f"n_trials {n}, but the objects had {trials} trials (n_candidates)")
        if audit.hold and audit.hold.n_grasps > successes:
            message = f"hold.n_grasps {audit.hold.n_grasps}, but the objects had {successes} "
            problems.append(message + "successes (n_success)")
        if isinstance(audit_trials, int):
            problems += _audit_sample_sizes(audit, audit_trials, objects)
    if audit.hold:
        hold = audit.hold
        for side in ("palm_down", "palm_up"):
            held = getattr(hold, f"n_held_{side}")
            if held > hold.n_grasps:
                problems.append(f"hold.n_held_{side} {held} > hold.n_grasps {hold.n_grasps}")
            fraction = getattr(hold, f"held_fraction_{side}")
            ratio(f"hold.held_fraction_{side}", fraction, held, hold.n_grasps, "hold.n_grasps")
    nominal, halved = audit.nominal_timestep_s, audit.audit_timestep_s
    if nominal is not None and halved is not None and abs(halved - nominal / 2) > 1e-12:
        problems.append(f"audit_timestep_s {halved:g} is not half nominal_timestep_s {nominal:g}")
    limits = _outcome_limits(root, manifest, None)
    if nominal is not None and limits is not None and abs(nominal - limits[0].timestep_s) > 1e-12:
        message = f"nominal_timestep_s {nominal:g}, trial_params.json timestep_s "
        problems.append(message + f"{limits[0].timestep_s:g}")
    for problem in problems:
        report.add("label-audit", "manifest.json", f"simulation.label_audit: {problem}")


def _audit_sample_sizes(
    audit: LabelAudit, audit_trials: int, objects: dict[str, dict[str, Any]]
) -> list[str]:
    """The label and hold audits' sample sizes against ``select_for_audit`` on the trials of
    the objects not rejected (see ``_check_label_audit``)."""
    audited = [row for row in objects.values() if row["status"] != "rejected"]
    trials = sum(row["n_candidates"] or 0 for row in audited)
    successes = sum(row["n_success"] or 0 for row in audited)
    problems = []
    samples = [("n_trials", audit.n_trials, trials, "trials", "n_candidates")]
    if audit.hold:
        samples.append(("hold.n_grasps", audit.hold.n_grasps, successes, "successes", "n_success"))
    for name, found, total, what, column in samples:
        expected = min(audit_trials, total)
        if found != expected:
            problems.append(
                f"{name} {found}, but the audit samples min(pipeline_config.simulate."
                f"audit_trials {audit_trials}, the {total} {what} of the objects not rejected "
                f"({column})) = {expected}"
            )
    return problems


def _check_trial_params(root: Path, manifest: GraspManifest, report: CheckReport) -> None:
    """The shipped trial settings are intact and are the ones the grasps name."""
    relpath = manifest.simulation.trial_params
    payload = json.loads((root / relpath).read_text())
    for problem in trial_params_problems(payload, manifest.format_version):
        report.add("hand", relpath, problem)
    if (
        isinstance(payload, dict)
        and payload.get("params_sha256") != manifest.simulation.params_sha256
    ):
        report.add("hand", relpath, "params_sha256 != manifest simulation.params_sha256")


def _failure_total(objects: dict[str, dict[str, Any]] | None) -> list[Stated]:
    """The card's failure-reason table covers every trial of the kept objects, released or
    not (``GraspStats.add_object``: each kept object's whole trial file), and a trial has a
    failure reason exactly when it failed (the trials contract, which ``read_trials``
    enforces): its rows sum to the kept objects' ``n_candidates - n_success`` in
    ``objects.parquet`` (whose rows the counts and filter-rule checks hold to the manifest
    and the grasps). Each reason's count needs the unreleased trials, so only the sum is
    held; a card of another wording (another heading) is not checked."""
    if objects is None:
        return []
    kept = [row for row in objects.values() if row["kept"]]
    failures = sum((row["n_candidates"] or 0) - (row["n_success"] or 0) for row in kept)
    return [
        Stated(
            "failure reasons table",
            r"^\| ([^|]+?) \| (\d+) \|$",
            (failures,),
            section="### Failure reasons (all trials of kept objects)",
            table="| reason | trials |",
            total="the kept objects' n_candidates - n_success (objects.parquet) sum to",
        )
    ]


def _card_statements(
    m: dict[str, Any], object_rows: dict[str, dict[str, Any]] | None = None
) -> list[Stated]:
    """What a grasp release's card (``graspdata.release.datacard``) states of its manifest
    (and, where ``objects.parquet`` could be read, of its rows ``object_rows``)."""
    counts, hand, split, rule = m["counts"], m["hand"], m["split"], m["filter"]
    grasps, ratios = counts["grasps"], split["ratios"]
    total, kept, objects = counts["grasps_total"], counts["objects_kept"], counts["objects_total"]
    config = m.get("pipeline_config") or {}
    dropped = [(f"dropped: {r}", n) for r, n in counts["drop_reasons"].items() if n]
    return [
        *card_figures.identity_statements(m, total, "release"),
        Stated(
            "summary: grasps, hand, objects kept and simulated",
            r"^(\d+) grasps of the (\S+) hand on (\d+) objects \((\d+) simulated\)",
            (total, hand["name"], kept, objects),
        ),
        Stated(
            "summary: train/val/test grasps",
            r"split per object into train/val/test \((\d+)/(\d+)/(\d+)\)",
            tuple(grasps[s] for s in layout.SPLITS),
        ),
        Stated(
            "summary: experiences and their order",
            r"The objects form a stream of (\d+) experiences, ordered `([^`]+)`",
            (kept, m["order"]["mode"]),
        ),
        Stated(
            "objects table",
            r"^\| (total|kept \(experiences\)|dropped: [^|]+?) \| (\d+) \|$",
            [("total", objects), ("kept (experiences)", kept), *dropped],
            table="| objects | count |",
            every=True,
        ),
        Stated(
            "grasps per split table",
            r"^\| (train|val|test|all) \| (\d+) \|",
            [*((s, grasps[s]) for s in layout.SPLITS), ("all", total)],
            table="| split | grasps | share |",
            every=True,
        ),
        Stated(
            "released successes and failures",
            r"^Released: (\d+) successful and (\d+) failed grasps\.$",
            (counts["grasps_success"], counts["grasps_failure"]),
        ),
        Stated(
            "filter",
            r"^Filter: at least (\d+) successful grasp\(s\) and a yield of at least (\S+) per",
            (rule["min_successes"], f"{rule['min_yield']:g}"),
        ),
        Stated(
            "instances",
            r"^- \*\*Instances\.\*\* (\d+) grasps of a (\S+) hand \((\d+) joints\) on (\d+) ",
            (total, hand["name"], len(hand["joint_names"]), kept),
        ),
        Stated(
            "split rule",
            r"^- \*\*Splits\.\*\* Per object ([^:\s]+):([^:\s]+):(\S+) \(train:val:test\)"
            r"(?: stratified by success)?, seed (\d+),",
            (*(f"{ratios[s]:g}" for s in layout.SPLITS), split["seed"]),
        ),
        Stated(
            "objects dropped",
            r"; (\d+) of (\d+) were dropped",
            (counts["objects_dropped"], objects),
        ),
        Stated(
            "provenance",
            r"Generated by graspdata (\S+) from pipeline `([^`]+)` \(config sha256 `([0-9a-f]+)…`",
            (
                m["software"].get("graspdata"),
                (config.get("pipeline") or {}).get("name"),
                m["pipeline_config_sha256"][:16],
            ),
        ),
        Stated(
            "simulation",
            r"simulated in MuJoCo (.+?) with the hand model in `[^`]+` "
            r"\(model sha256 `([0-9a-f]+)…`",
            (", ".join(m["simulation"]["mujoco_versions"]), hand["model_sha256"][:16]),
        ),
        Stated(
            "trial parameters",
            r"its settings are in `[^`]+` \(sha256 `([0-9a-f]+)…`\)",
            (m["simulation"]["params_sha256"][:16],),
        ),
        Stated("version", r"version (\S+) is immutable", (m["version"],)),
        Stated("format version", r"^- Release layout format (\S+)\.$", (m["format_version"],)),
        *_failure_total(object_rows),
    ]


def _check_content(root: Path, payload: dict[str, Any], report: CheckReport) -> None:
    """Every content check of a grasp release, in dependency order.

    The file list is the runner's to check (and no content check reads it), so a bad
    entry there does not hide the content; any other break of the model does.
    """
    manifest, _ = parse_grasp_manifest({**payload, "files": {}})
    if manifest is None:
        for name, _ in CONTENT_CHECKS:
            report.skip(name, "manifest.json breaks its schema")
        return
    with report.guard("manifest-config", "manifest.json"):
        _check_manifest_config(manifest, report)
        _check_simulate_config(root, manifest, report)
    objects = None
    with report.guard("table-schemas", layout.OBJECTS_TABLE):
        objects = _read_objects(root, report, manifest.format_version)
    if objects is None:
        for check in ("filter-rule", "experience-order", "clouds", "assets"):
            report.skip(check, "objects.parquet is missing or unreadable")
    else:
        with report.guard("counts", layout.OBJECTS_TABLE):
            _check_object_counts(manifest, objects, report)
        with report.guard("filter-rule", layout.OBJECTS_TABLE):
            _check_filter_rule(manifest, objects, report)
        with report.guard("experience-order", layout.OBJECTS_TABLE):
            _check_experience_order(manifest, objects, report)
            _check_order_rule(manifest, objects, report)
        rows = {oid: i for i, oid in enumerate(objects)}
        with report.guard("clouds", layout.CLOUDS):
            assets.check_clouds(root, manifest, rows, report)
        with report.guard("assets", layout.MESHES_DIR):
            assets.check_assets(root, manifest, objects, report)
    with report.guard("label-audit", "manifest.json"):
        _check_label_audit(root, manifest, objects, report)
    with report.guard("table-schemas", layout.GRASPS_DIR):
        _check_grasp_parts(root, manifest, objects, report)
    with report.guard("hand", layout.TRIAL_PARAMS):
        _check_trial_params(root, manifest, report)
    with report.guard("data-card", layout.DATA_CARD):
        assets.check_data_card(root, report)
    with report.guard(card_figures.CHECK[0], layout.DATA_CARD):
        statements = _card_statements(payload, objects)
        card_figures.check_card_figures(root, layout.DATA_CARD, statements, report)


def _manifest_problems(payload: dict[str, Any]) -> list[str]:
    return parse_grasp_manifest(payload)[1]


RELEASE_KIND = ReleaseKind(
    name=layout.KIND,
    format_version=layout.FORMAT_VERSION,
    schema=layout.MANIFEST_SCHEMA,
    content_checks=CONTENT_CHECKS,
    manifest_problems=_manifest_problems,
    check_content=_check_content,
    readable_majors=READABLE_MAJORS,
    checksums_since="3.2.0",
    release_files=grasp_release_files,
)
