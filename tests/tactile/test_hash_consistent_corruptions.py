"""Visual-tactile releases edited and then re-hashed, as a careless script would."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from graspdata.checks import check_release
from graspdata.release.manifest import list_files, manifest_bytes
from tests.release.corrupt import replace_column


def _rehash_tactile(root: Path) -> None:
    from graspdata.tactile import layout

    path = root / layout.MANIFEST
    manifest = json.loads(path.read_text())
    manifest["files"] = list_files(root)
    path.write_bytes(manifest_bytes(manifest))


def _tactile_table(column: str, edit: Callable[[list], None]) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        from graspdata.tactile import layout

        path = root / layout.TRIALS_TABLE
        table = pq.read_table(path)
        values = table.column(column).to_pylist()
        edit(values)
        pq.write_table(replace_column(table, column, values), path)
        _rehash_tactile(root)

    return corrupt


def _tactile_count(root: Path) -> None:
    from graspdata.tactile import layout

    path = root / layout.MANIFEST
    manifest = json.loads(path.read_text())
    manifest["counts"]["trials_per_split"]["test"] += 1
    path.write_bytes(manifest_bytes(manifest))
    _rehash_tactile(root)


def _flip(values: list) -> None:
    values[0] = not values[0]


# (kind, corruption, check that must fail, words its message must hold)
TACTILE_CASES = [
    (
        "a tactile trial's success label",
        _tactile_table("success", _flip),
        "table-schema",
        "trials.parquet: row 0 (",
    ),
    (
        "the tactile manifest's test count",
        _tactile_count,
        "counts",
        "manifest.json: counts.trials_per_split.test != ",
    ),
]


@pytest.mark.parametrize(("kind", "corrupt", "check", "words"), TACTILE_CASES)
def test_a_rehashed_tactile_corruption_fails_the_check(
    tactile_release, tmp_path, kind, corrupt, check, words
):
    root = Path(shutil.copytree(tactile_release, tmp_path / "tactile"))
    corrupt(root)
    report = check_release(root)
    assert not report.problems_of("file-hashes"), "the corruption must be hash-consistent"
    problems = report.problems_of(check)
    assert problems, f"{kind}: {check} passed; report: {report.lines()}"
    assert any(words in str(p) for p in problems), [str(p) for p in problems]
