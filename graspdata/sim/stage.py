"""The simulation stage: every candidate of every object through the validation trial.

Per object, ``WORKDIR/trials/<object_id>.parquet`` holds one row per candidate
(schema ``schemas/trials.schema.json``): the settled grasp, the pre-grasp and
closing target it came from, the label and the metrics, with the seed, the hash of
the trial parameters and the MuJoCo and hand versions, so any row can be
re-simulated from the files alone (``graspdata replay``). The parameters
themselves are in ``WORKDIR/trials/trial_params.json``. Each file carries a cache
key; a rerun with the same inputs skips the object, so runs resume.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pyarrow.parquet as pq

from graspdata.atomic import sha256_json, write_json_atomic
from graspdata.executors import Executor
from graspdata.hands import DEFAULT_HAND, HandSpec, get_hand
from graspdata.objects.mjcf import load_object_spec
from graspdata.objects.table import read_records, require_object_table
from graspdata.sim.chunks import (
    chunk_key,
    chunks_dir,
    remove_chunks,
    remove_empty_chunks_dir,
    run_chunked,
)
from graspdata.sim.object_trials import SimulateJob, settled_grasp_input, trial_input
from graspdata.stage import (
    Stage,
    StageContext,
    StageInputError,
    StageLine,
    StageStatus,
    StatusContext,
    combine_counts,
    parquet_rows,
    percent,
)
from graspdata.trial_params import TRIAL_PARAMS_FILE, SimParams, trial_params_payload
from graspdata.workdir import (
    candidates_dir,
    objects_dir,
    read_cache_key,
    trial_path,
    trials_dir,
)

log = logging.getLogger(__name__)

# Bump when the stage's output changes for the same inputs: invalidates caches.
SIM_STAGE_VERSION = 1


def write_trial_params(workdir: Path, params: SimParams) -> Path:
    """Store the trial parameters beside the trials (what ``params_sha256`` names)."""
    target = trials_dir(workdir) / TRIAL_PARAMS_FILE
    write_json_atomic(target, trial_params_payload(params))
    return target


@dataclass(frozen=True)
class SimulateOutcome:
    """What simulating one object produced."""

    object_id: str
    n_trials: int
    n_success: int
    cache_hit: bool
    seconds: float
    sim_steps: int
    cpu_seconds: float = 0.0  # CPU time of the workers that ran its trials


@dataclass
class SimulateStageSummary:
    """What a run of the simulation stage did."""

    outcomes: list[SimulateOutcome] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    audit: dict[str, Any] | None = None  # the half-timestep label audit, when one ran

    @property
    def n_trials(self) -> int:
        return sum(o.n_trials for o in self.outcomes)

    @property
    def n_success(self) -> int:
        return sum(o.n_success for o in self.outcomes)


def simulate_cache_key(job: SimulateJob, hand: HandSpec) -> str:
    """Hash of everything that determines an object's trial rows."""
    return sha256_json(
        {
            "stage_version": SIM_STAGE_VERSION,
            "candidates": read_cache_key(job.candidates_path),
            "params_sha256": job.params.params_hash(),
            "hand_sha256": hand.model_sha256,
            "mujoco": mujoco.__version__,
            "penetration": job.penetration,
        }
    )


def cached_outcome(job: SimulateJob, key: str) -> SimulateOutcome | None:
    """The outcome of an object whose trials file is up to date, else None."""
    target = job.out_dir / f"{job.object_id}.parquet"
    if not (target.is_file() and read_cache_key(target) == key):
        return None
    table = pq.read_table(target, columns=["success", "sim_steps"])
    n_success = int(np.sum(table.column("success").to_numpy()))
    steps = int(np.sum(table.column("sim_steps").to_numpy()))
    return SimulateOutcome(job.object_id, table.num_rows, n_success, True, 0.0, steps)


def build_trials(
    workdir: Path,
    params: SimParams,
    hand_name: str,
    executor: Executor | None = None,
    penetration: bool = True,
    show_progress: bool = False,
    chunk_size: int | None = None,
) -> SimulateStageSummary:
    """Simulate the candidates of every object that has them.

    An object whose trials file is up to date is a cache hit without a task; the others
    run as chunks of ``chunk_size`` candidates (default: ``default_chunk_size`` of the
    object, ``graspdata.sim.chunks``), so two workers stay busy to the end and a killed
    run resumes from its last finished chunk. The files are the same for every chunk
    size and executor.
    """
    start = time.perf_counter()
    out_dir = trials_dir(workdir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_trial_params(workdir, params)
    hand = get_hand(hand_name)
    jobs = []
    for record in read_records(workdir):
        path = candidates_dir(workdir) / f"{record['object_id']}.parquet"
        if record["status"] != "rejected" and path.is_file():
            object_dir = objects_dir(workdir) / record["object_id"]
            jobs.append(
                SimulateJob(
                    record["object_id"],
                    object_dir,
                    path,
                    hand_name,
                    params,
                    penetration,
                    out_dir,
                    hand.model_sha256,
                )
            )
    summary = SimulateStageSummary()
    outcomes: dict[int, SimulateOutcome] = {}
    pending: list[tuple[int, SimulateJob, str, int]] = []
    for index, job in enumerate(jobs):
        key = simulate_cache_key(job, hand)
        cached = cached_outcome(job, key)
        if cached is not None:
            outcomes[index] = cached
            remove_chunks(out_dir, job.object_id)
        else:
            n_candidates = pq.ParquetFile(job.candidates_path).metadata.num_rows
            pending.append((index, job, key, n_candidates))
    cached_trials = sum(o.n_trials for o in outcomes.values())
    run = run_chunked([p[1:] for p in pending], executor, chunk_size, show_progress, cached_trials)
    for position, (index, job, _, _) in enumerate(pending):
        if position in run.errors:
            summary.failures[job.object_id] = run.errors[position]
            continue
        chunks = run.chunks[position]
        outcomes[index] = SimulateOutcome(
            job.object_id,
            sum(c.n_trials for c in chunks),
            sum(c.n_success for c in chunks),
            all(c.cache_hit for c in chunks) and bool(chunks),
            sum(c.seconds for c in chunks),
            sum(c.sim_steps for c in chunks),
            sum(c.cpu_seconds for c in chunks),
        )
    remove_empty_chunks_dir(out_dir)
    summary.outcomes = [outcomes[i] for i in sorted(outcomes)]
    summary.seconds = time.perf_counter() - start
    return summary


def success_by_family(
    workdir: Path, object_ids: Collection[str] | None = None
) -> dict[str, tuple[int, int]]:
    """(successful trials, trials) per object family, from the workdir's trial files.

    ``object_ids``: only these objects (a run's outcomes), so the trial file an earlier run
    left for an object whose simulation failed now is not counted.
    """
    totals: dict[str, tuple[int, int]] = {}
    for record in read_records(workdir):
        path = trials_dir(workdir) / f"{record['object_id']}.parquet"
        if not path.is_file() or (object_ids is not None and record["object_id"] not in object_ids):
            continue
        success = pq.read_table(path, columns=["success"]).column("success").to_numpy()
        done, count = totals.get(record["family"], (0, 0))
        totals[record["family"]] = (done + int(success.sum()), count + len(success))
    return dict(sorted(totals.items()))


def format_success_by_family(totals: dict[str, tuple[int, int]]) -> str:
    """One line: ``family n/N (p %)`` for every family."""
    return ", ".join(
        f"{family} {done}/{count} ({100 * done / count:.0f} %)"
        for family, (done, count) in totals.items()
        if count
    )


AUDIT_FILE = "audit.json"


def run_label_audit(
    workdir: Path,
    params: SimParams,
    hand_name: str,
    n_trials: int,
    seed: int = 0,
    object_ids: Collection[str] | None = None,
    cache_key: str | None = None,
) -> dict[str, Any]:
    """Re-run ``n_trials`` seeded random trials of the workdir at half the timestep.

    The nominal labels are the recorded ones. Then ``n_trials`` seeded random successes
    get the hold test (``graspdata.sim.audit.audit_holds``: hand fixed, 1 s, palm down
    and palm up). The summary (agreement of the success label and of the full label
    with its failure reason; under ``"hold"`` the successes held each way) is written
    to ``WORKDIR/trials/audit.json``, from where releases record it. ``object_ids``:
    only these objects' trials (a run's), not files left by objects no longer in it.
    ``cache_key`` (``audit_key``) is stored with it, so a rerun of the same trials reuses it.
    """
    from graspdata.sim.audit import LabelAudit, TrialLabel, audit_labels, select_for_audit

    hand = get_hand(hand_name)
    records: dict[str, dict[str, Any]] = {}
    for path in sorted(trials_dir(workdir).glob("*.parquet")):
        if object_ids is not None and path.stem not in object_ids:
            continue
        for row in pq.read_table(path).to_pylist():
            records[row["grasp_id"]] = row
    chosen = select_for_audit(sorted(records), n_trials, seed)
    audits = []
    for object_id in sorted({records[g]["object_id"] for g in chosen}):
        ids = [g for g in chosen if records[g]["object_id"] == object_id]
        nominal = {
            g: TrialLabel.from_record(records[g]["success"], records[g]["failure_reason"])
            for g in ids
        }
        spec = load_object_spec(objects_dir(workdir) / object_id)
        pairs = [(g, trial_input(records[g])) for g in ids]
        audits.append(audit_labels(hand, spec, params, pairs, nominal_labels=nominal))
    summary = LabelAudit.combine(audits).to_dict() if audits else {"n_trials": 0}
    summary["seed"] = seed
    summary["hold"] = _hold_audit(workdir, params, hand, records, n_trials, seed)
    keyed = summary if cache_key is None else {**summary, AUDIT_KEY: cache_key}
    write_json_atomic(trials_dir(workdir) / AUDIT_FILE, keyed)
    return summary


AUDIT_KEY = "cache_key"  # in audit.json: the trials and settings it audited
AUDIT_VERSION = 1  # raised when graspdata.sim.audit changes what an audit measures


def audited_object_ids(workdir: Path) -> list[str]:
    """The objects an audit samples from: the object table's usable ones with trials."""
    return [
        r["object_id"]
        for r in read_records(workdir)
        if r["status"] != "rejected" and trial_path(workdir, r["object_id"]).is_file()
    ]


def audit_key(workdir: Path, params_sha256: str, hand: str, n_trials: int, seed: int) -> str:
    """What an audit's figures depend on: every audited object's trial file (by its cache
    key), the trial parameters, the hand, the sample size, the seed and the audit code."""
    trial_keys = {o: read_cache_key(trial_path(workdir, o)) for o in audited_object_ids(workdir)}
    return sha256_json(
        {
            "audit_version": AUDIT_VERSION,
            "trials": trial_keys,
            "params_sha256": params_sha256,
            "hand": hand,
            "n_trials": n_trials,
            "seed": seed,
        }
    )


def current_audit(workdir: Path, key: str) -> dict[str, Any] | None:
    """``WORKDIR/trials/audit.json`` when it audited what ``key`` names, else None: a
    release publishes an audit only of the trials and settings it is made from."""
    try:
        audit = json.loads((trials_dir(workdir) / AUDIT_FILE).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(audit, dict) or audit.pop(AUDIT_KEY, None) != key:
        return None
    return audit


def _hold_audit(
    workdir: Path,
    params: SimParams,
    hand: HandSpec,
    records: dict[str, dict[str, Any]],
    n_grasps: int,
    seed: int,
) -> dict[str, Any]:
    """Hold test of ``n_grasps`` seeded random successes, palm down and palm up."""
    from graspdata.sim.audit import HoldAudit, audit_holds, select_for_audit

    successes = sorted(g for g, row in records.items() if row["success"])
    chosen = select_for_audit(successes, n_grasps, seed)
    audits = []
    for object_id in sorted({records[g]["object_id"] for g in chosen}):
        pairs = [
            (g, settled_grasp_input(records[g]))
            for g in chosen
            if records[g]["object_id"] == object_id
        ]
        spec = load_object_spec(objects_dir(workdir) / object_id)
        audits.append(audit_holds(hand, spec, params, pairs))
    return HoldAudit.combine(audits).to_dict() if audits else {"n_grasps": 0}


def _require_candidates(workdir: Path) -> None:
    """Refuse to simulate a workdir whose usable objects have no candidates at all."""
    require_object_table(workdir, "simulate")
    usable = [r["object_id"] for r in read_records(workdir) if r["status"] != "rejected"]
    if usable and not any((candidates_dir(workdir) / f"{o}.parquet").is_file() for o in usable):
        raise StageInputError(
            f"{candidates_dir(workdir)}: no candidates for any of the {len(usable)} usable "
            "objects; run the sample stage before simulate"
        )


def _run(ctx: StageContext) -> SimulateStageSummary:
    config = ctx.config
    assert config.simulate is not None
    _require_candidates(ctx.workdir)
    hand = config.sample.hand if config.sample is not None else DEFAULT_HAND
    result = build_trials(
        ctx.workdir,
        config.simulate.sim_params(),
        hand,
        ctx.executor,
        penetration=config.simulate.penetration,
        show_progress=ctx.show_progress,
        chunk_size=ctx.chunk_size,
    )
    rate = result.n_success / result.n_trials if result.n_trials else 0.0
    log.info(
        "simulate: %d trials, %d successful (%.1f %%) on %d objects in %.1f s",
        result.n_trials,
        result.n_success,
        100 * rate,
        len(result.outcomes),
        result.seconds,
    )
    log.info(
        "simulate: success by family: %s",
        format_success_by_family(
            success_by_family(ctx.workdir, {o.object_id for o in result.outcomes})
        ),
    )
    if config.simulate.audit_trials:
        from graspdata.sim.audit import format_audit, format_hold_audit

        params = config.simulate.sim_params()
        n_trials, seed = config.simulate.audit_trials, config.pipeline.seed
        key = audit_key(ctx.workdir, params.params_hash(), hand, n_trials, seed)
        result.audit = current_audit(ctx.workdir, key)
        if result.audit is None:
            result.audit = run_label_audit(
                ctx.workdir,
                params,
                hand,
                n_trials,
                seed,
                object_ids=audited_object_ids(ctx.workdir),
                cache_key=key,
            )
        log.info("simulate: %s", format_audit(result.audit))
        log.info("simulate: %s", format_hold_audit(result.audit["hold"]))
    for object_id, error in result.failures.items():
        log.warning("simulate failed for %s: %s", object_id, error)
    return result


def _line(sim: SimulateStageSummary, seconds: float) -> StageLine:
    fresh = [o for o in sim.outcomes if not o.cache_hit]
    ran = sum(o.n_trials for o in fresh)
    rate = f", {ran / seconds:.1f} trials/s" if ran and seconds > 0 else ""
    return StageLine(
        "simulate",
        seconds,
        f"{sim.n_trials} trials",
        len(sim.outcomes) - len(fresh),
        len(sim.failures),
        f"success {sim.n_success}/{sim.n_trials} ({percent(sim.n_success, sim.n_trials)})" + rate,
        facts={"failures": dict(sim.failures), "n_success": sim.n_success},
    )


def _status(ctx: StatusContext) -> StageStatus:
    config, workdir = ctx.config, ctx.workdir
    assert config.simulate is not None
    hand = get_hand(config.sample.hand if config.sample is not None else DEFAULT_HAND)
    params = config.simulate.sim_params()
    failed_ids = ctx.run.failed.get("simulate", {})
    done = pending = stale = failed = present = expected = 0
    for record in read_records(workdir):
        object_id = record["object_id"]
        candidates = candidates_dir(workdir) / f"{object_id}.parquet"
        if record["status"] == "rejected" or not candidates.is_file():
            continue
        job = SimulateJob(
            object_id,
            objects_dir(workdir) / object_id,
            candidates,
            hand.name,
            params,
            config.simulate.penetration,
            trials_dir(workdir),
        )
        key = simulate_cache_key(job, hand)
        expected += parquet_rows(candidates)
        path = trials_dir(workdir) / f"{object_id}.parquet"
        if path.is_file() and read_cache_key(path) == key:
            done += 1
            present += parquet_rows(path)
            continue
        chunk_rows = 0
        folder = chunks_dir(trials_dir(workdir), object_id)
        for chunk in sorted(folder.glob("*.parquet")) if folder.is_dir() else []:
            start, stop = (int(x) for x in chunk.stem.split("-"))
            if read_cache_key(chunk) == chunk_key(key, start, stop):
                chunk_rows += parquet_rows(chunk)
        present += chunk_rows
        if object_id in failed_ids:
            failed += 1
        elif path.is_file() and not chunk_rows:
            stale += 1
        else:
            pending += 1
    detail = f"trials {present}/{expected}"
    state = combine_counts(done, pending, stale, failed)
    return StageStatus("simulate", state, done, pending, stale, failed, detail)


STAGE = Stage("simulate", _run, _line, _status)
