"""Visual-tactile cost model: a measured slice of ``pipelines/visual-tactile.toml``, extrapolated.

    python benchmarks/bench_tactile.py                      # 1 of 10 trials per condition
    python benchmarks/bench_tactile.py --trials 2 --workers 2
    python benchmarks/bench_tactile.py --workdir W          # reuse W's object stage

Runs the full config's object stage (cached in ``--workdir``) and then its tactile stage
with ``--trials`` trials per condition instead of 10, from no cached trials, on the local
process pool, and publishes and checks the release. Reports wall time, the CPU time of the
workers (``RUSAGE_CHILDREN``; it includes their start-up), trials per second, CPU seconds
per trial, bytes per trial on disk and the success rates by factor; then extrapolates to the
full config's trials: CPU-hours, and wall time on the measured number of workers assuming
free cores (CPU time / workers). Ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.config import load_config
from graspdata.executors import make_executor
from graspdata.objects.stage import build_objects
from graspdata.resources import pipeline_path
from graspdata.tactile.run import run_tactile_stage
from graspdata.workdir import tactile_dir


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _folder_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def _rates(rows: list[dict[str, Any]], key: str) -> dict[str, str]:
    totals: dict[Any, list[int]] = defaultdict(lambda: [0, 0])
    for row in rows:
        totals[row[key]][0] += int(row["success"])
        totals[row[key]][1] += 1
    return {str(k): f"{ok}/{n}" for k, (ok, n) in totals.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1, help="trials per condition (full: 10)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--workdir", type=Path, default=None, help="keeps the object stage")
    args = parser.parse_args()
    full = load_config(pipeline_path("visual-tactile"))
    assert full.tactile is not None and full.objects is not None
    section = full.tactile.model_copy(update={"trials_per_condition": args.trials})
    config = full.model_copy(
        update={
            "tactile": section,
            "pipeline": full.pipeline.model_copy(update={"name": "visual-tactile-slice"}),
        }
    )
    with tempfile.TemporaryDirectory() as tmp:
        workdir = args.workdir or Path(tmp) / "work"
        objects_start = time.perf_counter()
        build_objects(workdir, full.objects)
        objects_s = time.perf_counter() - objects_start
        shutil.rmtree(tactile_dir(workdir), ignore_errors=True)  # no cached trials
        cpu_before = _children_cpu_s()
        start = time.perf_counter()
        with make_executor("local", args.workers) as executor:
            result = run_tactile_stage(workdir, config, Path(tmp) / "releases", None, executor)
        wall_s = time.perf_counter() - start
        cpu_s = _children_cpu_s() - cpu_before
        assert result.release is not None, result.trials.failures
        rows = pq.read_table(result.release.path / "trials.parquet").to_pylist()
        release_bytes = _folder_bytes(result.release.path)
    n = len(rows)
    full_trials = n * full.tactile.trials_per_condition // args.trials
    report = {
        "trials": n,
        "workers": args.workers,
        "objects_stage_s": round(objects_s, 1),
        "tactile_wall_s": round(wall_s, 1),
        "trials_per_s": round(n / wall_s, 2),
        "worker_cpu_s_per_trial": round(cpu_s / n, 3),
        "worker_cpu_share": round(cpu_s / (wall_s * args.workers), 2),
        "bytes_per_trial": round(release_bytes / n),
        "success": f"{sum(r['success'] for r in rows)}/{n}",
        "by_weight": _rates(rows, "weight_level"),
        "by_force_ma": _rates(rows, "force_level"),
        "by_direction": _rates(rows, "direction"),
        "by_object": _rates(rows, "object_id"),
        "full_trials": full_trials,
        "full_cpu_h": round(full_trials * cpu_s / n / 3600, 2),
        "full_wall_min_on_free_cores": round(full_trials * cpu_s / n / args.workers / 60, 1),
        "full_release_gb": round(full_trials * release_bytes / n / 1e9, 2),
    }
    for key, value in report.items():
        print(f"{key:32s} {value}")
    print(json.dumps(report))


if __name__ == "__main__":
    main()
