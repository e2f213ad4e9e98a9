"""The Cornell-benchmark release kind: its manifest rules and content checks.

The shared runner (:mod:`graspdata.checks.runner`) checks the manifest, safe paths,
every listed file with its size and sha256, and nothing unlisted. Here: each benchmark
folder is complete and agrees with the release manifest; each task table has its schema
and the benchmark's tasks; counts agree at every level; every task's validation images
are exactly the ones the documented split rule draws; no image is in two tasks or both
in a task and left out; every task holds the images its partition rule gives it and
every benchmark partitions the source's images (:mod:`graspdata.cornell.membership`); and
the data card.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from graspdata.checks import card_figures
from graspdata.checks.assets import check_data_card
from graspdata.checks.card_figures import Stated
from graspdata.checks.report import CheckReport
from graspdata.cornell.benchmark_manifest import parse_benchmark_manifest
from graspdata.cornell.benchmarks import (
    MANIFEST,
    MANIFEST_KIND,
    TASK_TABLE,
    TASK_TABLE_SCHEMA,
    split_ids,
    split_seed,
)
from graspdata.cornell.membership import check_membership, check_source_images
from graspdata.cornell.release import (
    BENCHMARKS_DIR,
    DATA_CARD,
    FORMAT_VERSION,
    KIND,
    MANIFEST_SCHEMA,
    CornellManifest,
    benchmark_path,
    parse_cornell_manifest,
)
from graspdata.release.file_kinds import FileRule, ReleaseFiles, exact
from graspdata.release.kinds import ReleaseKind

CONTENT_CHECKS: tuple[tuple[str, str], ...] = (
    ("benchmark-files", "every benchmark folder has its task table and manifest, and no other"),
    ("task-tables", "tasks.parquet obeys its schema and names the benchmark's tasks"),
    ("task-counts", "task, benchmark and release counts agree with the task tables"),
    ("task-splits", "every task's validation images are the ones the split rule draws"),
    ("image-unique", "no image is in two tasks, or in a task and left out"),
    (
        "task-membership",
        "every task holds the images its benchmark's partition rule gives it, by the labels "
        "of the task tables (Shape by the shape map, Object by object, Width by the binning)",
    ),
    (
        "source-images",
        "every benchmark's tasks and left-out images are the source's images, as many as the "
        "manifest states and the same in every benchmark",
    ),
    ("data-card", "data_card.md has front matter and the datasheet sections"),
    card_figures.CHECK,
)
_TABLE_CHECKS = ("task-tables", "task-counts", "task-splits", "image-unique")
_RELEASE_CHECKS = ("task-membership", "source-images")


def _read_benchmark(
    root: Path, name: str, manifest: CornellManifest, report: CheckReport
) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
    """The benchmark's manifest and task rows, or None (with problems) when unusable."""
    folder = benchmark_path(name)
    for file in (TASK_TABLE, MANIFEST):
        if not (root / folder / file).is_file():
            report.add("benchmark-files", f"{folder}/{file}", "missing")
            return None
    where = f"{folder}/{MANIFEST}"
    try:
        info = json.loads((root / folder / MANIFEST).read_text())
    except json.JSONDecodeError as error:
        report.add("benchmark-files", where, f"not valid JSON ({error})")
        return None
    _, problems = parse_benchmark_manifest(info)
    for problem in problems:  # schemas/cornell-benchmark.schema.json
        report.add("benchmark-files", where, problem)
    if problems:
        return None
    if info.get("kind") != MANIFEST_KIND or info.get("benchmark") != name:
        found = (info.get("kind"), info.get("benchmark"))
        report.add(
            "benchmark-files", where, f"kind, benchmark {found} != {MANIFEST_KIND!r}, {name!r}"
        )
        return None
    if info["task_order"] != [t["name"] for t in info["tasks"]]:
        report.add("benchmark-files", where, "task_order != the names of tasks in index order")
    summary = manifest.benchmarks[name]
    if info["task_order"] != summary.task_order:
        report.add("benchmark-files", where, "task_order != the release manifest's")
    table = pq.read_table(root / folder / TASK_TABLE)
    if not table.schema.equals(TASK_TABLE_SCHEMA, check_metadata=False):
        report.add("task-tables", f"{folder}/{TASK_TABLE}", f"schema {table.schema} != task table")
        return None
    return info, table.to_pylist()


def _check_table(
    folder: str, info: dict[str, Any], rows: list[dict[str, Any]], report: CheckReport
) -> None:
    file = f"{folder}/{TASK_TABLE}"
    names = {t["index"]: t["name"] for t in info["tasks"]}
    for row in rows:
        if names.get(row["task_index"]) != row["task"]:
            message = (
                f"image {row['image_id']}: task {row['task']!r} is not task {row['task_index']}"
            )
            report.add("task-tables", file, message)
        if row["split"] not in ("train", "val"):
            report.add("task-tables", file, f"image {row['image_id']}: split {row['split']!r}")


def _check_counts(
    folder: str,
    info: dict[str, Any],
    rows: list[dict[str, Any]],
    manifest: CornellManifest,
    name: str,
    report: CheckReport,
) -> None:
    where = f"{folder}/{MANIFEST}"
    found = Counter((r["task_index"], r["split"]) for r in rows)
    for task in info["tasks"]:
        index = task["index"]
        actual = (found[index, "train"] + found[index, "val"], found[index, "train"])
        actual += (found[index, "val"],)
        claimed = (task["n_images"], task["n_train"], task["n_val"])
        if actual != claimed:
            message = f"task {task['name']}: images/train/val {claimed}, the table has {actual}"
            report.add("task-counts", where, message)
    counts = info["counts"]
    totals = {"images_in_tasks": len(rows), "train": sum(r["split"] == "train" for r in rows)}
    totals["val"] = len(rows) - totals["train"]
    for key, value in totals.items():
        if counts[key] != value:
            report.add("task-counts", where, f"counts.{key} = {counts[key]}, the table has {value}")
    summary = manifest.benchmarks[name]
    if (summary.images, summary.train, summary.val) != tuple(totals.values()):
        claimed = (summary.images, summary.train, summary.val)
        report.add(
            "task-counts", MANIFEST, f"benchmarks.{name}: {claimed} != {tuple(totals.values())}"
        )


def _check_splits(
    folder: str, name: str, info: dict[str, Any], rows: list[dict[str, Any]], report: CheckReport
) -> None:
    for task in info["tasks"]:
        mine = [r for r in rows if r["task_index"] == task["index"]]
        seed = split_seed(info["seed"], name, task["index"])
        expected = split_ids([r["image_id"] for r in mine], info["train_fraction"], seed)
        val = sorted(r["image_id"] for r in mine if r["split"] == "val")
        if val != list(expected.val):
            message = (
                f"task {task['name']}: validation images {val} != the rule's {list(expected.val)}"
            )
            report.add("task-splits", f"{folder}/{TASK_TABLE}", message)


def _check_unique(
    folder: str, info: dict[str, Any], rows: list[dict[str, Any]], report: CheckReport
) -> None:
    file = f"{folder}/{TASK_TABLE}"
    for image_id, number in sorted(Counter(r["image_id"] for r in rows).items()):
        if number > 1:
            report.add("image-unique", file, f"image {image_id} appears {number} times")
    in_tasks = {r["image_id"] for r in rows}
    for reason, ids in info["excluded_image_ids"].items():
        for image_id in sorted(in_tasks & set(ids)):
            report.add(
                "image-unique", file, f"image {image_id} is in a task and left out ({reason})"
            )


def _card_statements(m: dict[str, Any], infos: dict[str, dict[str, Any]]) -> list[Stated]:
    """What a Cornell card (``graspdata.cornell.card``) states of the release manifest and of
    the benchmark manifests ``infos`` (those that could be read)."""
    source = m["source"]
    statements = [
        *card_figures.identity_statements(m, source["images"], "cornell"),
        Stated(
            "benchmarks table",
            r"^\| (\S+) \| (\d+) \| (\d+) \| (\d+) \| (\d+) \|$",
            [
                (name, len(b["task_order"]), b["images"], b["train"], b["val"])
                for name, b in m["benchmarks"].items()
            ],
            section="## Composition",
            table="| benchmark | tasks | images | train | val |",
            every=True,
        ),
        Stated(
            "source images",
            r"\((\d+) images, seed (\d+), synthesis key `([0-9a-f]+)`\)",
            (source["images"], source["seed"], source["synthesis_key"][:12]),
        ),
    ]
    for name, info in infos.items():
        excluded = info["counts"]["excluded"]
        statements += [
            Stated(
                "tasks table",
                r"^\| (\d+) \| ([^|]+?) \| (\d+) \| (\d+) \| (\d+) \|$",
                [
                    (t["index"], t["name"], t["n_images"], t["n_train"], t["n_val"])
                    for t in info["tasks"]
                ],
                section=f"### {name}",
                table="| task | name | images | train | val |",
                every=True,
            ),
            Stated(
                "images left out",
                r"^Left out: (.*)\.$",
                (", ".join(f"{r} ({n})" for r, n in excluded.items()) or "nothing",),
                section=f"### {name}",
            ),
        ]
    return statements


def _check_content(root: Path, payload: dict[str, Any], report: CheckReport) -> None:
    manifest, _ = parse_cornell_manifest({**payload, "files": {}})
    if manifest is None:
        for name, _ in CONTENT_CHECKS:
            report.skip(name, "manifest.json breaks its schema")
        return
    expected = [benchmark_path(name) for name in manifest.benchmarks]
    if sorted(manifest.layout.benchmarks) != sorted(expected):
        report.add("benchmark-files", MANIFEST, f"layout.benchmarks != {sorted(expected)}")
    if (root / BENCHMARKS_DIR).is_dir():
        for folder in sorted((root / BENCHMARKS_DIR).iterdir()):
            if folder.name not in manifest.benchmarks:
                report.add("benchmark-files", f"{BENCHMARKS_DIR}/{folder.name}", "not a benchmark")
    tables: dict[str, tuple[dict[str, Any], list[dict[str, Any]]]] = {}
    for name in manifest.benchmarks:
        folder, read = benchmark_path(name), None
        with report.guard("benchmark-files", folder):
            read = _read_benchmark(root, name, manifest, report)
        if read is None:
            for check in _TABLE_CHECKS:
                report.skip(check, f"{folder} is incomplete or unreadable")
            continue
        info, rows = read
        tables[name] = read
        with report.guard("task-tables", folder):
            _check_table(folder, info, rows, report)
        with report.guard("task-counts", folder):
            _check_counts(folder, info, rows, manifest, name, report)
        with report.guard("task-splits", folder):
            _check_splits(folder, name, info, rows, report)
        with report.guard("image-unique", folder):
            _check_unique(folder, info, rows, report)
    if not tables:
        for check in _RELEASE_CHECKS:
            report.skip(check, "no benchmark folder is complete and readable")
    with report.guard("task-membership", BENCHMARKS_DIR):
        check_membership(tables, report)
    with report.guard("source-images", BENCHMARKS_DIR):
        check_source_images(tables, manifest, report)
    with report.guard("data-card", DATA_CARD):
        check_data_card(root, report)
    with report.guard(card_figures.CHECK[0], DATA_CARD):
        infos = {name: info for name, (info, _) in tables.items()}
        card_figures.check_card_figures(root, DATA_CARD, _card_statements(payload, infos), report)


def cornell_release_files(root: Path, manifest: dict[str, Any]) -> ReleaseFiles:
    """What ``graspdata.cornell.release`` writes: each benchmark folder's task table and
    manifest (no images: they stay in the workdir), and the card (no plots)."""
    folder = f"{re.escape(BENCHMARKS_DIR)}/[^/]+"
    rules = (
        FileRule(f"{folder}/{re.escape(TASK_TABLE)}", f"{BENCHMARKS_DIR}/<name>/{TASK_TABLE}"),
        FileRule(f"{folder}/{re.escape(MANIFEST)}", f"{BENCHMARKS_DIR}/<name>/{MANIFEST}"),
        exact(DATA_CARD),
    )
    return ReleaseFiles(KIND, rules)


RELEASE_KIND = ReleaseKind(
    name=KIND,
    format_version=FORMAT_VERSION,
    schema=MANIFEST_SCHEMA,
    content_checks=CONTENT_CHECKS,
    manifest_problems=lambda payload: parse_cornell_manifest(payload)[1],
    check_content=_check_content,
    checksums_since="1.1.0",
    release_files=cornell_release_files,
)
