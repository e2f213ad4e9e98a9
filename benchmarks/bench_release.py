"""Release benchmark: write, check and read throughput for synthetic grasp rows.

    python benchmarks/bench_release.py [--objects 300] [--rows 1000000] [--repeats 3]
    python benchmarks/bench_release.py --quick        # 30 objects, 100k rows, 1 repeat

Builds one real object with the object stage and clones its folder for every object id
(the release copies object files, it does not care that they are equal), writes
synthetic trials that obey the trial schema (``tests/release/synthetic.py``; a fixture,
not data), then times, per repeat: publishing the release (failures included, so
every trial row is a released grasp row; without the built-in verification), running
``graspdata check`` on it, and reading it back (all grasps with pyarrow and pandas,
three columns, one experience's row group, all clouds). Prints a table and ends with
one JSON line of medians.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import zarr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.release.synthetic

from graspdata.checks import check_release  # noqa: E402
from graspdata.config import ObjectSetConfig, ObjectsStageConfig, parse_config  # noqa: E402
from graspdata.objects.stage import build_objects  # noqa: E402
from graspdata.objects.table import read_records, write_table  # noqa: E402
from graspdata.release import layout  # noqa: E402
from graspdata.release.stage import run_release_stage  # noqa: E402
from graspdata.workdir import objects_dir
from tests.release.synthetic import fast_processing, write_synthetic_trials  # noqa: E402


def build_workdir(root: Path, n_objects: int, rows: int) -> Path:
    """One processed box cloned ``n_objects`` times, plus ``rows`` synthetic trials."""
    import trimesh

    meshes = root / "meshes"
    meshes.mkdir(parents=True)
    trimesh.creation.box((0.05, 0.06, 0.08)).export(meshes / "box.stl")
    work = root / "work"
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=meshes)],
        processing=fast_processing().model_copy(update={"point_count": 2048}),
    )
    build_objects(work, config)
    template = read_records(work)[0]
    records = []
    for i in range(n_objects):
        object_id = f"bench_{i:04d}"
        shutil.copytree(objects_dir(work) / template["object_id"], objects_dir(work) / object_id)
        records.append({**template, "object_id": object_id, "name": object_id})
    shutil.rmtree(objects_dir(work) / template["object_id"])
    write_table(work, records)
    per_object = np.full(n_objects, rows // n_objects)
    per_object[: rows % n_objects] += 1
    candidates = {r["object_id"]: (int(n), 0.6) for r, n in zip(records, per_object, strict=True)}
    write_synthetic_trials(work, candidates, seed=0)
    return work


def _config():
    return parse_config(
        {
            "pipeline": {"name": "bench", "stages": ["release"]},
            "split": {"include_failures": True},
            "release": {},
        }
    )


def _timed(function, *args, **kwargs) -> tuple[float, object]:
    start = time.perf_counter()
    result = function(*args, **kwargs)
    return time.perf_counter() - start, result


def run_once(work: Path, out: Path) -> dict[str, float]:
    """One repeat: publish, check, read; seconds and sizes."""
    write_s, summary = _timed(run_release_stage, work, _config(), out, None, verify=False)
    release = summary.path
    check_s, report = _timed(check_release, release)
    if not report.ok:
        raise SystemExit("benchmark release fails its checks:\n" + "\n".join(report.lines()))
    read_s, table = _timed(pq.read_table, release / "grasps")
    pandas_s, _ = _timed(pd.read_parquet, release / "grasps")
    columns_s, _ = _timed(
        pq.read_table, release / "grasps", columns=["object_id", "split", "success"]
    )
    objects = pq.read_table(release / "objects.parquet").to_pylist()
    middle = objects[len(objects) // 2]
    start = time.perf_counter()
    experience = pq.ParquetFile(release / middle["grasps_file"]).read_row_groups(
        layout.object_row_groups(middle)
    )
    experience_s = time.perf_counter() - start
    assert experience.num_rows == middle["n_train"] + middle["n_val"] + middle["n_test"]
    clouds_s, points = _timed(
        lambda: np.asarray(zarr.open_group(release / "clouds.zarr", mode="r")["points"][:])
    )
    grasp_bytes = sum(p.stat().st_size for p in (release / "grasps").glob("*.parquet"))
    return {
        "rows": table.num_rows,
        "arrow_mb": table.nbytes / 1e6,
        "parquet_mb": grasp_bytes / 1e6,
        "clouds_mb": points.nbytes / 1e6,
        "write_s": write_s,
        "check_s": check_s,
        "read_s": read_s,
        "read_pandas_s": pandas_s,
        "read_3_columns_s": columns_s,
        "read_one_experience_ms": experience_s * 1e3,
        "read_clouds_s": clouds_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=300)
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="30 objects, 100k rows, 1 repeat")
    args = parser.parse_args()
    if args.quick:
        args.objects, args.rows, args.repeats = 30, 100_000, 1

    with tempfile.TemporaryDirectory(prefix="bench_release_") as tmp:
        root = Path(tmp)
        setup_s, work = _timed(build_workdir, root, args.objects, args.rows)
        runs = [run_once(work, root / f"releases_{i}") for i in range(args.repeats)]
    median = {key: statistics.median(run[key] for run in runs) for key in runs[0]}
    rows = median["rows"]
    result = {
        "objects": args.objects,
        "rows": int(rows),
        "repeats": args.repeats,
        "setup_s": round(setup_s, 2),
        "grasps_parquet_mb": round(median["parquet_mb"], 1),
        "grasps_arrow_mb": round(median["arrow_mb"], 1),
        "write_s": round(median["write_s"], 2),
        "write_rows_per_s": round(rows / median["write_s"]),
        "write_arrow_mb_per_s": round(median["arrow_mb"] / median["write_s"], 1),
        "check_s": round(median["check_s"], 2),
        "check_rows_per_s": round(rows / median["check_s"]),
        "read_s": round(median["read_s"], 3),
        "read_rows_per_s": round(rows / median["read_s"]),
        "read_arrow_mb_per_s": round(median["arrow_mb"] / median["read_s"], 1),
        "read_pandas_s": round(median["read_pandas_s"], 3),
        "read_3_columns_s": round(median["read_3_columns_s"], 3),
        "read_one_experience_ms": round(median["read_one_experience_ms"], 2),
        "read_clouds_s": round(median["read_clouds_s"], 3),
        "clouds_mb": round(median["clouds_mb"], 2),
    }
    width = max(len(k) for k in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {value}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
