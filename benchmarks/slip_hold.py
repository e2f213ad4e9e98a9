"""Slow slip: how long the gravity hold must be, measured as label changes and steps per trial.

    python benchmarks/slip_hold.py WORKDIR [--workers 2] [--per-object 0] [--json OUT]

Re-runs every candidate of a workdir (objects and candidates already built, e.g. by
``graspdata run``) under trial-protocol variants that differ only in the gravity
phase (``VARIANTS``: its length, the object speed under which it ends early, and
MuJoCo's no-slip solver). The variants named ``*reference*`` hold the object under
gravity for a fixed 3 or 5 s before the same shake; they stand in for an independent
hold test. A success that a variant keeps but a reference drops is a slow slip that
the variant lets through (``escaped``). Per variant: successes, labels changed from
``--baseline``, escapes against each reference, and the mean MuJoCo steps per trial,
which is what the hold costs (steps are counted, not timed, so the figures do not
depend on machine load; the no-slip solver's cost per step is timed separately).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pyarrow.parquet as pq

from graspdata.hands import get_hand
from graspdata.objects.table import read_records
from graspdata.sim.object_trials import ObjectTrials
from graspdata.trial_params import SimParams
from graspdata.workdir import candidates_dir, objects_dir

# The gravity phase before this study (issue #16 part 4): soft friction, 0.1-0.3 s, 1 cm/s.
BEFORE = {
    "noslip_iterations": 0,
    "gravity_min_s": 0.1,
    "gravity_max_s": 0.3,
    "gravity_stable_speed_mps": 0.01,
}
# name -> SimParams overrides of the gravity phase ("default": SimParams() as shipped).
VARIANTS: dict[str, dict[str, float]] = {
    "before": BEFORE,
    "before_hold_1.0s": {**BEFORE, "gravity_min_s": 1.0, "gravity_max_s": 1.2},
    "before_hold_1.5s": {**BEFORE, "gravity_min_s": 1.5, "gravity_max_s": 1.7},
    "before_still_2mm/s_max1.5s": {
        **BEFORE,
        "gravity_stable_speed_mps": 0.002,
        "gravity_max_s": 1.5,
    },
    "before_reference_3s": {**BEFORE, "gravity_min_s": 3.0, "gravity_max_s": 3.0},
    "noslip_0.3s": {**BEFORE, "noslip_iterations": 2},
    "noslip_hold_1.5s": {
        **BEFORE,
        "noslip_iterations": 2,
        "gravity_min_s": 1.5,
        "gravity_max_s": 1.7,
    },
    "noslip_still_1mm/s_max1.5s": {"gravity_stable_speed_mps": 0.001},
    "default": {},
    "reference_3s": {"gravity_min_s": 3.0, "gravity_max_s": 3.0},
    "reference_5s": {"gravity_min_s": 5.0, "gravity_max_s": 5.0},
}


def _object_labels(
    args: tuple[str, Path, Path, str, int, list[str]],
) -> dict[str, dict[str, tuple[bool, str | None, int]]]:
    """Per variant: grasp id -> (success, failure reason, steps) for one object."""
    object_id, object_dir, candidates_path, hand_name, per_object, names = args
    rows = pq.read_table(candidates_path).to_pylist()
    if per_object:
        rows = rows[:per_object]
    hand = get_hand(hand_name)
    labels = {}
    for name in names:
        params = dataclasses.replace(SimParams(), **VARIANTS[name])
        trials = ObjectTrials(hand, object_dir, params)
        labels[name] = {}
        for row in rows:
            result = trials.run(row)
            reason = None if result.failure_reason is None else str(result.failure_reason)
            labels[name][row["grasp_id"]] = (result.success, reason, result.steps)
    return labels


def _summary(
    name: str,
    by_grasp: dict[str, tuple[bool, str | None, int]],
    baseline: dict[str, tuple[bool, str | None, int]],
    references: dict[str, dict[str, tuple[bool, str | None, int]]],
) -> dict[str, object]:
    ids = sorted(by_grasp)
    row: dict[str, object] = {
        "variant": name,
        "overrides": VARIANTS[name],
        "trials": len(ids),
        "successes": sum(by_grasp[g][0] for g in ids),
        "labels_changed_vs_baseline": sum(by_grasp[g][0] != baseline[g][0] for g in ids),
        "mean_steps_per_trial": statistics.fmean(by_grasp[g][2] for g in ids),
    }
    for ref_name, reference in references.items():
        escaped = [g for g in ids if by_grasp[g][0] and not reference[g][0]]
        row[f"escaped_vs_{ref_name}"] = len(escaped)
        row[f"escaped_examples_vs_{ref_name}"] = escaped[:5]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("workdir", type=Path)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--per-object", type=int, default=0, help="candidates per object (0 = all)")
    parser.add_argument("--hand", default="dlr_hit_2")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated names")
    parser.add_argument("--baseline", default="before", help="what label changes are counted from")
    args = parser.parse_args()
    names = list(dict.fromkeys([args.baseline, *args.variants.split(",")]))
    jobs = [
        (
            r["object_id"],
            objects_dir(args.workdir) / r["object_id"],
            candidates_dir(args.workdir) / f"{r['object_id']}.parquet",
            args.hand,
            args.per_object,
            names,
        )
        for r in read_records(args.workdir)
        if r["status"] != "rejected"
    ]
    merged: dict[str, dict[str, tuple[bool, str | None, int]]] = {n: {} for n in names}
    with ProcessPoolExecutor(args.workers) as pool:
        for labels in pool.map(_object_labels, jobs):
            for name, by_grasp in labels.items():
                merged[name].update(by_grasp)
    references = {n: merged[n] for n in names if "reference" in n}
    rows = [_summary(n, merged[n], merged[args.baseline], references) for n in names]
    base_steps = float(rows[0]["mean_steps_per_trial"])  # type: ignore[arg-type]
    escape_columns = [f"escaped_vs_{n}" for n in references]
    print(
        f"{'variant':28s} {'successes':>9s} {'changed':>7s} "
        + " ".join(f"{c[11:]:>20s}" for c in escape_columns)
        + f" {'steps/trial':>11s} {'x ' + args.baseline:>10s}"
    )
    for row in rows:
        steps = float(row["mean_steps_per_trial"])  # type: ignore[arg-type]
        print(
            f"{row['variant']:28s} {row['successes']:9d} {row['labels_changed_vs_baseline']:7d} "
            + " ".join(f"{row[c]:20d}" for c in escape_columns)
            + f" {steps:11.1f} {steps / base_steps:10.2f}"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
