"""Object-stage benchmark: seconds per object, hull gap and step rate of each object on a plane.

    python benchmarks/bench_objects.py [--ycb 8] [--egad-cells A0,C2,E4,G6] [--repeats 3]

Builds the objects in one process (per-core figures), from scratch (no cache), then drops
each object on a plane, lets it settle and times ``mj_step`` while it rests on its hulls.
Prints a table and ends with one JSON line. Medians over ``--repeats`` timing runs.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from graspdata.config import ObjectSetConfig, ObjectsStageConfig
from graspdata.objects.mjcf import drop_scene_spec
from graspdata.objects.processing import ObjectJob, process_object
from graspdata.objects.stage import enumerate_sets


def step_rate(
    object_dir: Path, settle_steps: int, timed_steps: int, repeats: int
) -> tuple[float, int]:
    """Median steps/s of the resting object, and its contact count (0 = fell through)."""
    model = drop_scene_spec(object_dir, height_m=0.15).compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=settle_steps)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=timed_steps)
        rates.append(timed_steps / (time.perf_counter() - start))
    return statistics.median(rates), int(data.ncon)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ycb", type=int, default=8, help="YCB-like objects")
    parser.add_argument("--egad-cells", default="A0,C2,E4,G6", help="EGAD-like cells ('' = none)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timed-steps", type=int, default=5000)
    args = parser.parse_args()

    sets = [ObjectSetConfig(source="ycb-like", count=args.ycb)]
    if args.egad_cells:
        sets.append(ObjectSetConfig(source="egad-like", cells=args.egad_cells.split(",")))
    config = ObjectsStageConfig(sets=sets)
    start = time.perf_counter()
    sources = enumerate_sets(config, seed=0)
    enumerate_seconds = time.perf_counter() - start

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for source in sources:
            start = time.perf_counter()
            outcome = process_object(ObjectJob(source, config.processing, Path(tmp)))
            total = time.perf_counter() - start
            record = outcome.record
            row = {
                "object_id": record["object_id"],
                "status": record["status"],
                "n_hulls": record["n_hulls"],
                "hull_vertices": sum(record["hull_vertices"] or []),
                "hull_gap_mm": float("nan")
                if record.get("hull_gap_m") is None
                else 1000 * record["hull_gap_m"],
                "build_s": total,
                "decompose_s": outcome.seconds.get("decompose", float("nan")),
            }
            if record["status"] != "rejected":
                rate, contacts = step_rate(
                    Path(tmp) / source.object_id, 1000, args.timed_steps, args.repeats
                )
                row.update(steps_per_s=rate, contacts=contacts)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)

    built = [r for r in rows if "steps_per_s" in r]
    columns = ("hulls", "verts", "gap mm", "build s", "coacd s", "steps/s", "ncon")
    print(f"{'object':28} " + " ".join(f"{c:>8}" for c in columns))
    for r in rows:
        print(
            f"{r['object_id']:28} {r['n_hulls'] or 0:8d} {r['hull_vertices']:8d} "
            f"{r['hull_gap_mm']:8.2f} {r['build_s']:8.2f} {r['decompose_s']:8.2f} "
            f"{r.get('steps_per_s', 0):8.0f} {r.get('contacts', 0):8d}"
        )
    summary = {
        "objects": len(rows),
        "rejected": len(rows) - len(built),
        "enumerate_s": enumerate_seconds,
        "median_build_s_per_object": statistics.median(r["build_s"] for r in rows),
        "median_decompose_s_per_object": statistics.median(r["decompose_s"] for r in built),
        "max_build_s_per_object": max(r["build_s"] for r in rows),
        "median_drop_steps_per_s": statistics.median(r["steps_per_s"] for r in built),
        "min_drop_steps_per_s": min(r["steps_per_s"] for r in built),
        "max_hull_gap_mm": max(r["hull_gap_mm"] for r in built),
        "all_resting_on_contacts": bool(np.all([r["contacts"] > 0 for r in built])),
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
