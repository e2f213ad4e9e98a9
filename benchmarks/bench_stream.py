"""Streaming benchmark: samples/s of ``ExperienceStream`` against a raw pyarrow read.

    python benchmarks/bench_stream.py [--objects 300] [--rows 1000000] [--repeats 3]
    python benchmarks/bench_stream.py --quick      # 60 objects, 200k rows, 1 repeat (< 1 min)
    python benchmarks/bench_stream.py --release releases/x/1.0.0   # an existing release

Builds a release of successful synthetic grasps (seed 000's default: successes only,
split 6:2:2) with the release writer: one processed box cloned per object id
(``bench_release.build_workdir``), trials from ``tests/release/synthetic.py`` (a
fixture, not data). Then streams its train split with batch 512 and times, per repeat:

- ``raw``: the bound, pyarrow reading the same row groups and columns, nothing else
  (each experience's train row group, a group of consecutive experiences per call);
- ``batched``: batched mode, clouds per batch (the headline ``samples_per_s``);
  ``batched_1_worker`` / ``batched_2_workers`` the same through
  ``StreamLoader(num_workers=..., persistent_workers=False)``, a fresh loader per epoch
  (worker start included); ``batched_2_workers_persistent`` one loader with the default
  persistent workers, reused over epochs as a trainer does, timed on its epochs after
  the first; ``batched_stacked_clouds`` with one cloud per sample;
  ``batched_augmented`` / ``batched_stacked_augmented`` with seed 000's augmentation;
- ``per_sample``: per-sample mode collated by ``collate_grasps`` (0 and 2 workers);
- ``..._step``: the same with a simulated training step of ``--step-ms`` per batch
  (``time.sleep``, which leaves the CPU free, as a GPU step does), reported as epoch
  seconds beside ``step_alone_s`` (the sleeps alone);
- ``main_cpu_us_per_sample``: CPU time of the trainer's process (all its threads) per
  sample, for 0, 1 and 2 workers, and its ratio to 0 workers.

Slow configurations stream only their first ``--cap`` samples. Resident memory is
sampled every 20 batches of one batched pass; ``rss_growth_mb`` is its largest value
minus the value after the first 10 % of the samples (the warm-up). Prints a table,
ends with one JSON line.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.release.synthetic
sys.path.insert(0, str(Path(__file__).resolve().parent))  # for bench_release

from bench_release import build_workdir  # noqa: E402

from graspdata.config import parse_config  # noqa: E402
from graspdata.objects.table import read_records  # noqa: E402
from graspdata.release.stage import run_release_stage  # noqa: E402
from graspdata.stream import ExperienceStream, StreamLoader, open_release  # noqa: E402
from graspdata.stream.columns import SAMPLE_COLUMNS  # noqa: E402
from graspdata.stream.gather import GROUP_EXPERIENCES  # noqa: E402
from graspdata.transforms import Augmentation  # noqa: E402
from tests.release.synthetic import write_synthetic_trials  # noqa: E402

BATCH = 512


def build_release(root: Path, n_objects: int, rows: int) -> Path:
    """Publish ``rows`` successful synthetic grasps on ``n_objects`` objects."""
    work = build_workdir(root, n_objects, 0)  # the objects; trials are written below
    ids = [record["object_id"] for record in read_records(work)]
    per_object = np.full(n_objects, rows // n_objects)
    per_object[: rows % n_objects] += 1
    write_synthetic_trials(work, {i: (int(n), 1.0) for i, n in zip(ids, per_object, strict=True)})
    config = parse_config({"pipeline": {"name": "bench", "stages": ["release"]}, "release": {}})
    return run_release_stage(work, config, root / "releases", None, verify=False).path


def rss_mb() -> float:
    """Current resident set size of this process (MB)."""
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * 4096 / 1e6


def raw_read(release_path: Path) -> int:
    """Read every experience's train row group with pyarrow; the samples it holds.

    The same bytes as the stream, read the fastest plain way: the columns the stream
    decodes (``SAMPLE_COLUMNS`` but ``split``, which row-group statistics prove), and
    the row groups of ``GROUP_EXPERIENCES`` consecutive experiences of a part file per
    ``read_row_groups`` call, as the stream's read-ahead groups them.
    """
    import pyarrow.parquet as pq

    release = open_release(release_path)
    columns = [c for c in SAMPLE_COLUMNS if c != "split"]
    files: dict[str, pq.ParquetFile] = {}
    experiences = release.experiences()
    samples = 0
    for start in range(0, len(experiences), GROUP_EXPERIENCES):
        by_file: dict[str, list[int]] = {}
        for experience in experiences[start : start + GROUP_EXPERIENCES]:
            group = experience.row_groups["train"]
            if group is not None:
                by_file.setdefault(experience.grasps_file, []).append(group)
        for relpath, groups in by_file.items():
            if relpath not in files:
                files[relpath] = release.parquet_file(relpath)
            samples += files[relpath].read_row_groups(groups, columns=columns).num_rows
    return samples


def count(items: Iterable[dict], cap: int | None, step_s: float = 0.0) -> int:
    """Consume batches until ``cap`` samples (all when None); the samples seen.

    ``step_s``: sleep this long per batch, a training step that leaves the CPU free.
    """
    seen = 0
    for batch in items:
        seen += len(batch["experience"])
        if step_s:
            time.sleep(step_s)
        if cap is not None and seen >= cap:
            break
    return seen


def main_cpu_s() -> float:
    """CPU seconds used so far by this process, all threads (not the workers)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure_rss(release_path: Path) -> tuple[float, float]:
    """(RSS after the first 10 % of samples, largest RSS later) over one batched pass, MB.

    The first tenth warms up what a stream keeps for good (pyarrow's memory pool, the
    read-ahead groups, numpy's allocations); growth after it is what scales with data.
    """
    stream = ExperienceStream(release_path, batch_size=BATCH)
    warm = stream.total_samples // 10
    seen, baseline, peak = 0, None, 0.0
    for index, batch in enumerate(stream):
        seen += len(batch["experience"])
        if baseline is None and seen >= warm:
            baseline = rss_mb()
        if index % 20 == 0:
            peak = max(peak, rss_mb())
    assert baseline is not None
    return baseline, max(peak, rss_mb())


def configurations(path: Path, cap: int, step_s: float) -> dict[str, Callable[[], int]]:
    """name -> run returning the samples it streamed."""
    release = open_release(path)  # opened once, as a trainer does
    persistent: dict[bool, StreamLoader] = {}

    def batched(
        workers: int = 0, capped: bool = False, step: bool = False, **options
    ) -> Callable[[], int]:
        def run() -> int:
            stream = ExperienceStream(release, batch_size=BATCH, **options)
            if workers == 0:
                return count(stream, cap if capped else None, step_s if step else 0.0)
            loader = StreamLoader(stream, num_workers=workers, persistent_workers=False)
            return count(loader, cap if capped else None, step_s if step else 0.0)

        return run

    def batched_persistent(step: bool = False) -> Callable[[], int]:
        def run() -> int:
            if step not in persistent:  # its first epoch starts the workers, untimed
                stream = ExperienceStream(release, batch_size=BATCH)
                persistent[step] = StreamLoader(stream, num_workers=2)  # persistent: the default
                count(persistent[step], None)
            loader = persistent[step]
            loader.stream.set_epoch(loader.stream.epoch + 1)
            return count(loader, None, step_s if step else 0.0)

        return run

    def per_sample(workers: int) -> Callable[[], int]:
        def run() -> int:
            stream = ExperienceStream(release, loader_batch_size=BATCH)
            loader = StreamLoader(stream, num_workers=workers, persistent_workers=False)
            return count(loader, cap)

        return run

    augmentation = Augmentation()
    return {
        "raw": lambda: raw_read(path),
        "batched": batched(),
        "batched_1_worker": batched(workers=1),
        "batched_2_workers": batched(workers=2),
        "batched_2_workers_persistent": batched_persistent(),
        "batched_step": batched(step=True),
        "batched_1_worker_step": batched(workers=1, step=True),
        "batched_2_workers_step": batched(workers=2, step=True),
        "batched_2_workers_persistent_step": batched_persistent(step=True),
        "batched_stacked_clouds": batched(capped=True, clouds="per_sample"),
        "batched_augmented": batched(augmentation=augmentation),
        "batched_stacked_augmented": batched(
            capped=True, clouds="per_sample", augmentation=augmentation
        ),
        "per_sample": per_sample(0),
        "per_sample_2_workers": per_sample(2),
    }


def step_alone_s(batches: int, step_s: float) -> float:
    """Seconds of ``batches`` sleeps of ``step_s``: the training steps without loading."""
    begin = time.perf_counter()
    for _ in range(batches):
        time.sleep(step_s)
    return time.perf_counter() - begin


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=300)
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cap", type=int, default=50_000, help="samples of slow configs")
    parser.add_argument("--step-ms", type=float, default=1.0, help="simulated step per batch")
    parser.add_argument("--release", type=Path, help="stream this release instead of building")
    parser.add_argument("--quick", action="store_true", help="60 objects, 200k rows, 1 repeat")
    args = parser.parse_args()
    if args.quick:
        args.objects, args.rows, args.repeats, args.cap = 60, 200_000, 1, 20_000

    with tempfile.TemporaryDirectory(prefix="bench_stream_") as tmp:
        start = time.perf_counter()
        path = args.release or build_release(Path(tmp), args.objects, args.rows)
        setup_s = time.perf_counter() - start
        release = open_release(path)
        step_s = args.step_ms / 1000
        runs = configurations(path, args.cap, step_s)
        rates: dict[str, list[float]] = {name: [] for name in runs}
        seconds: dict[str, list[float]] = {name: [] for name in runs}
        cpu_us: dict[str, list[float]] = {name: [] for name in runs}
        steps: list[float] = []
        for _ in range(args.repeats):
            for name, run in runs.items():
                begin, cpu_begin = time.perf_counter(), main_cpu_s()
                samples = run()
                elapsed = time.perf_counter() - begin
                rates[name].append(samples / elapsed)
                seconds[name].append(elapsed)
                cpu_us[name].append((main_cpu_s() - cpu_begin) / samples * 1e6)
            train = sum(e.num_grasps("train") for e in release.experiences())
            steps.append(step_alone_s(-(-train // BATCH), step_s))
        rss_base, rss_peak = measure_rss(path)
    median = {name: statistics.median(values) for name, values in rates.items()}
    epoch_s = {name: statistics.median(values) for name, values in seconds.items()}
    cpu = {name: statistics.median(values) for name, values in cpu_us.items()}
    step_s_median = statistics.median(steps)
    worker_rows = (
        "batched",
        "batched_1_worker",
        "batched_2_workers",
        "batched_2_workers_persistent",
    )
    result = {
        "objects": len(release.experiences()),
        "grasps": release.manifest.counts.grasps_total,
        "train_samples": sum(e.num_grasps("train") for e in release.experiences()),
        "batch_size": BATCH,
        "repeats": args.repeats,
        "setup_s": round(setup_s, 1),
        **{f"{name}_samples_per_s": round(rate) for name, rate in median.items()},
        "rss_after_warmup_mb": round(rss_base, 1),
        "samples_per_s": round(median["batched"]),
        "raw_samples_per_s": round(median["raw"]),
        "raw_ratio": round(median["batched"] / median["raw"], 3),
        "rss_growth_mb": round(rss_peak - rss_base, 1),
        "step_ms": args.step_ms,
        "step_alone_s": round(step_s_median, 3),
        **{f"{name}_step_epoch_s": round(epoch_s[f"{name}_step"], 3) for name in worker_rows},
        **{
            f"{name}_step_ratio": round(
                epoch_s[f"{name}_step"] / max(epoch_s["batched"], step_s_median), 3
            )
            for name in worker_rows
        },
        **{
            f"{name}_rate_ratio": round(median[name] / median["batched"], 3) for name in worker_rows
        },
        **{f"{name}_main_cpu_us_per_sample": round(cpu[name], 3) for name in worker_rows},
        **{f"{name}_main_cpu_ratio": round(cpu[name] / cpu["batched"], 3) for name in worker_rows},
    }
    width = max(len(key) for key in result)
    for key, value in result.items():
        print(f"{key:<{width}}  {value}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
