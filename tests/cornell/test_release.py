"""The pipeline's Cornell stage publishes a checked release; careless edits are named."""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import graspdata
from graspdata.checks import check_release, kind_checks
from graspdata.cornell.reader import open_cornell
from graspdata.cornell.stage import cornell_benchmarks_dir, cornell_data_dir
from graspdata.cornell.stream import benchmark_experiences
from graspdata.release.integrity import PARQUET_WRITE
from graspdata.release.kinds import get_kind
from tests.release.corrupt import load_manifest, save_manifest

BENCHMARK = "width5"


def _release(workdir: Path) -> Path:
    return workdir / "releases" / "cornell-test-cornell" / "1.0.0"


@pytest.fixture
def release_copy(workdir, tmp_path):
    return Path(shutil.copytree(_release(workdir), tmp_path / "release"))


def test_the_stage_publishes_a_release_that_passes_every_check(workdir):
    root = _release(workdir)
    report = check_release(root)
    assert report.ok, "\n".join(report.lines())
    names = [name for name, _ in kind_checks(get_kind("cornell-benchmarks"))]
    assert [c["name"] for c in report.to_json()["checks"]] == names
    assert {c["status"] for c in report.to_json()["checks"]} == {"passed"}
    manifest = load_manifest(root)
    assert (manifest["kind"], manifest["format_version"]) == ("cornell-benchmarks", "1.1.0")
    for name in manifest["benchmarks"]:
        for file in ("tasks.parquet", "manifest.json"):
            published = (root / "benchmarks" / name / file).read_bytes()
            assert published == (cornell_benchmarks_dir(workdir) / name / file).read_bytes()
    info = json.loads((root / "benchmarks" / BENCHMARK / "manifest.json").read_text())
    assert info["source"]["root"] == "cornell/data"  # not this machine's absolute path


def test_the_release_names_no_path_of_this_machine(workdir):
    """Same data, same bytes: neither the workdir nor the install location is recorded."""
    package = str(Path(graspdata.__file__).parent)
    for path in _release(workdir).rglob("*.json"):
        text = path.read_text()
        assert str(workdir) not in text and package not in text, path


def test_a_published_benchmark_streams_as_experiences(workdir):
    source = open_cornell(cornell_data_dir(workdir), round_to_pixels=False)
    tasks = benchmark_experiences(source, _release(workdir) / "benchmarks" / BENCHMARK)
    assert [t.index for t in tasks] == list(range(5))
    assert sum(len(t.train) + len(t.val) for t in tasks) == 10


def _edit_table(
    edit: Callable[[list[dict]], list[dict]], benchmark: str = BENCHMARK
) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        path = root / "benchmarks" / benchmark / "tasks.parquet"
        table = pq.read_table(path)
        rows = pa.Table.from_pylist(edit(table.to_pylist()), schema=table.schema)
        pq.write_table(rows, path, **PARQUET_WRITE)
        save_manifest(root, load_manifest(root))

    return corrupt


def _edit_json(relpath: str, edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        path = root / relpath
        value = json.loads(path.read_text())
        edit(value)
        path.write_text(json.dumps(value, indent=2, sort_keys=True) + "\n")
        save_manifest(root, load_manifest(root))

    return corrupt


def _val_to_train(rows: list[dict]) -> list[dict]:
    first = next(r for r in rows if r["split"] == "val")
    return [{**r, "split": "train"} if r is first else r for r in rows]


def _train_to_val(rows: list[dict]) -> list[dict]:
    first = next(r for r in rows if r["split"] == "train")
    return [{**r, "split": "val"} if r is first else r for r in rows]


def _duplicate_row(rows: list[dict]) -> list[dict]:
    other = next(r for r in rows if r["task_index"] != rows[0]["task_index"])
    return [*rows, {**rows[0], "task": other["task"], "task_index": other["task_index"]}]


def _wrong_task_name(rows: list[dict]) -> list[dict]:
    return [{**rows[0], "task": "no-such-task"}, *rows[1:]]


def _bump_task(info: dict) -> None:
    info["tasks"][0]["n_train"] += 1


def _drop_rules(info: dict) -> None:
    del info["rules"]


def _swap_order(manifest: dict) -> None:
    order = manifest["benchmarks"][BENCHMARK]["task_order"]
    order[0], order[1] = order[1], order[0]


def _bump_summary(manifest: dict) -> None:
    manifest["benchmarks"][BENCHMARK]["val"] += 1


def _future_format(manifest: dict) -> None:
    manifest["format_version"] = "9.0.0"


def _climbing_name(manifest: dict) -> None:
    manifest["benchmarks"]["../../outside"] = manifest["benchmarks"].pop(BENCHMARK)


def _drop_benchmark(root: Path) -> None:
    shutil.rmtree(root / "benchmarks" / BENCHMARK)
    save_manifest(root, load_manifest(root))


def _stray_folder(root: Path) -> None:
    shutil.copytree(root / "benchmarks" / BENCHMARK, root / "benchmarks" / "width7")
    save_manifest(root, load_manifest(root))


def _move_image(image_id: int, task_index: int) -> Callable[[list[dict]], list[dict]]:
    """The row of ``image_id`` moved into the task at ``task_index`` (name and index)."""

    def edit(rows: list[dict]) -> list[dict]:
        task = next(r["task"] for r in rows if r["task_index"] == task_index)
        return [
            {**r, "task": task, "task_index": task_index} if r["image_id"] == image_id else r
            for r in rows
        ]

    return edit


def _swap_images(a: int, b: int) -> Callable[[list[dict]], list[dict]]:
    """Images ``a`` and ``b`` trade tasks (and splits): every count stays."""

    def edit(rows: list[dict]) -> list[dict]:
        places = {r["image_id"]: {k: r[k] for k in ("task", "task_index", "split")} for r in rows}
        places[a], places[b] = places[b], places[a]
        return [{**r, **places[r["image_id"]]} for r in rows]

    return edit


def _image_lost(root: Path) -> None:
    """A train image of the Shape benchmark dropped from its table and from every count
    (its task's, the benchmark's, the release summary's): only the source's size is left to
    tell, and the images the rule puts in that task."""
    path = root / "benchmarks" / "shape" / "tasks.parquet"
    table = pq.read_table(path)
    rows = table.to_pylist()
    lost = next(r for r in rows if r["split"] == "train")
    kept = [r for r in rows if r is not lost]
    pq.write_table(pa.Table.from_pylist(kept, schema=table.schema), path, **PARQUET_WRITE)
    info_path = root / "benchmarks" / "shape" / "manifest.json"
    info = json.loads(info_path.read_text())
    task = next(t for t in info["tasks"] if t["index"] == lost["task_index"])
    task["n_images"] -= 1
    task["n_train"] -= 1
    info["counts"]["images_in_tasks"] -= 1
    info["counts"]["train"] -= 1
    info_path.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n")
    manifest = load_manifest(root)
    manifest["benchmarks"]["shape"]["images"] -= 1
    manifest["benchmarks"]["shape"]["train"] -= 1
    save_manifest(root, manifest)


def _more_source_images(manifest: dict) -> None:
    manifest["source"]["images"] += 1


def _card_task_row(root: Path) -> None:
    """The data card's first Width-5 task given one training image more, then rehashed."""
    path = root / "data_card.md"
    text = path.read_text()
    heading = text.index(f"### {BENCHMARK}\n")
    row = re.compile(r"^\| 0 \| (\S+) \| (\d+) \| (\d+) \| (\d+) \|$", re.M).search(text, heading)
    assert row is not None
    images, train, val = (int(v) for v in row.groups()[1:])
    edited = f"| 0 | {row[1]} | {images + 1} | {train + 1} | {val} |"
    path.write_text(text[: row.start()] + edited + text[row.end() :])
    save_manifest(root, load_manifest(root))


def _add_file(relpath: str, data: Callable[[Path], bytes]) -> Callable[[Path], None]:
    """A file no writer writes, listed with its hash."""

    def corrupt(root: Path) -> None:
        (root / relpath).parent.mkdir(parents=True, exist_ok=True)
        (root / relpath).write_bytes(data(root))
        save_manifest(root, load_manifest(root))

    return corrupt


def _pickled(_root: Path) -> bytes:
    import pickle

    return pickle.dumps([1, 2, 3])


BENCHMARK_FILE = f"benchmarks/{BENCHMARK}/manifest.json"
TABLE_FILE = f"benchmarks/{BENCHMARK}/tasks.parquet"
T, B, M = TABLE_FILE, BENCHMARK_FILE, "manifest.json"
CORRUPTIONS = {
    # name: (edit, check that must fail, text its message must hold, file it names)
    "val image moved to train": (_edit_table(_val_to_train), "task-splits", "validation", T),
    "train image moved to val": (_edit_table(_train_to_val), "task-splits", "the rule's", T),
    "image in two tasks": (_edit_table(_duplicate_row), "image-unique", "appears 2", T),
    "task named wrongly": (_edit_table(_wrong_task_name), "task-tables", "no-such-task", T),
    "task count": (_edit_json(B, _bump_task), "task-counts", "images/train/val", B),
    "rules dropped": (_edit_json(B, _drop_rules), "benchmark-files", "rules", B),
    "task order": (_edit_json(M, _swap_order), "benchmark-files", "task_order", B),
    "release summary": (_edit_json(M, _bump_summary), "task-counts", f"benchmarks.{BENCHMARK}", M),
    "benchmark folder removed": (_drop_benchmark, "benchmark-files", "missing", T),
    "image in another shape's task": (
        _edit_table(_move_image(104, 3), "shape"),
        "task-membership",
        "image 104: category 'box' is in task round, the shape map gives rectangular",
        "benchmarks/shape/tasks.parquet",
    ),
    "image in another object's task": (
        _edit_table(_move_image(103, 1), "object"),
        "task-membership",
        "image 103: object 1 is in task object-2 of object 2",
        "benchmarks/object/tasks.parquet",
    ),
    "width tasks of another score order": (
        _edit_table(_swap_images(101, 109)),
        "task-membership",
        "cut from one score order they share",
        "benchmarks/width10/tasks.parquet",
    ),
    "width task sizes not the binning's": (
        _edit_table(_move_image(101, 2)),
        "task-membership",
        "task sizes [1, 2, 3, 2, 2], the binning's for 10 images are [2, 2, 2, 2, 2]",
        B,
    ),
    "image lost from a task and every count": (
        _image_lost,
        "source-images",
        "counts.images_in_source = 10, its tasks and left-out images are 9",
        "benchmarks/shape/manifest.json",
    ),
    "source images not the benchmarks'": (
        _edit_json(M, _more_source_images),
        "source-images",
        "the release manifest's source.images = 11",
        B,
    ),
    "data card of another task size": (
        _card_task_row,
        "card-figures",
        f"tasks table (section '### {BENCHMARK}'): rows (0, width-00, 3, 2, 1) the manifest does "
        "not give; lacks the manifest's (0, width-00, 2, 1, 1)",
        "data_card.md",
    ),
    "a pickle beside the card": (
        _add_file("tasks.pkl", _pickled),
        "file-kinds",
        "a pickle-like file (.pkl): loading one can run code",
        "tasks.pkl",
    ),
    "an earlier task table kept in a benchmark folder": (
        _add_file(
            f"benchmarks/{BENCHMARK}/tasks-old.parquet", lambda root: (root / T).read_bytes()
        ),
        "file-kinds",
        "no cornell-benchmarks release holds such a file (benchmarks/ holds "
        "benchmarks/<name>/tasks.parquet, benchmarks/<name>/manifest.json)",
        f"benchmarks/{BENCHMARK}/tasks-old.parquet",
    ),
    "an image copied into the release": (
        _add_file("images/pcd0100r.png", lambda root: b"\x89PNG\r\n"),
        "file-kinds",
        "no cornell-benchmarks release holds such a file (it holds benchmarks/, data_card.md)",
        "images/pcd0100r.png",
    ),
    "folder of no benchmark": (
        _stray_folder,
        "benchmark-files",
        "not a benchmark",
        "benchmarks/width7",
    ),
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_a_rehashed_corruption_is_named(release_copy, name):
    corrupt, check, text, file = CORRUPTIONS[name]
    corrupt(release_copy)
    report = check_release(release_copy)
    assert report.status("file-hashes") == "passed"  # re-hashed: only the content is wrong
    problems = report.problems_of(check)
    assert problems, "\n".join(report.lines())
    assert any(text in p.message and p.file == file for p in problems), [str(p) for p in problems]
