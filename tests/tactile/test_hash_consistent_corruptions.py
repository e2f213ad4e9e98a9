"""Visual-tactile releases edited and then re-hashed, as a careless script would."""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import zarr

from graspdata.atomic import sha256_json
from graspdata.checks import check_release
from graspdata.release.integrity import PARQUET_WRITE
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
        pq.write_table(replace_column(table, column, values), path, **PARQUET_WRITE)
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


def _trials_table(edit: Callable[[list[dict]], None]) -> Callable[[Path], None]:
    """Edit the rows of trials.parquet (as dicts), then rehash."""

    def corrupt(root: Path) -> None:
        from graspdata.tactile import layout

        path = root / layout.TRIALS_TABLE
        table = pq.read_table(path)
        rows = table.to_pylist()
        edit(rows)
        pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), path, **PARQUET_WRITE)
        _rehash_tactile(root)

    return corrupt


def _swap_with_a_test_failure(train_success: bool):
    """A train trial (a success or a failure) and a test failure of one object trade splits:
    totals unchanged (and, for two failures, every count per label too)."""

    def swap(rows: list[dict]) -> None:
        for train in rows:
            if train["success"] != train_success or train["split"] != "train":
                continue
            test = next(
                (
                    r
                    for r in rows
                    if r["object_id"] == train["object_id"] and not r["success"]
                    and r["split"] == "test"
                ),
                None,
            )  # fmt: skip
            if test is not None:
                train["split"], test["split"] = "test", "train"
                return
        raise AssertionError("the fixture has no object with such a train and a test failure")

    return swap


def _drop_an_onset(rows: list[dict]) -> None:
    """A success that slipped past the threshold (and held) loses its onset."""
    next(r for r in rows if r["success"] and r["slip_onset_s"] is not None)["slip_onset_s"] = None


def _other_reason(rows: list[dict]) -> None:
    row = next(
        r for r in rows if r["failure_reason"] in ("dropped_during_lift", "dropped_during_hold")
    )
    row["failure_reason"] = "not_lifted"


def _zero_the_end_of_a_success(root: Path) -> None:
    """A success's sequences zeroed from the middle on, as a truncated recording leaves."""
    from graspdata.tactile import layout

    rows = pq.read_table(root / layout.TRIALS_TABLE).to_pylist()
    index = next(r["row"] for r in rows if r["success"])
    group = zarr.open_group(root / layout.TRIALS_ZARR, mode="r+")
    for name in ("tactile", "slip_m", "object_rise_m"):
        values = group[name][index]
        values[len(values) // 2 :] = 0
        group[name][index] = values
    _rehash_tactile(root)


def _edit_sequence(
    name: str, edit: Callable[[np.ndarray, list[str]], None], level_ma: int = 50
) -> Callable[[Path], None]:
    """``edit(values, joint_names)`` one trial's ``name`` sequence (time x channel), the
    first trial at ``level_ma``, then rehash."""

    def corrupt(root: Path) -> None:
        from graspdata.tactile import layout

        rows = pq.read_table(root / layout.TRIALS_TABLE).to_pylist()
        row = next(r for r in rows if r["force_level"] == level_ma)
        names = json.loads((root / layout.MANIFEST).read_text())["sensors"]["joint_names"]
        array = zarr.open_group(root / layout.TRIALS_ZARR, mode="r+")[name]
        values = np.asarray(array[row["row"]])
        edit(values, names)
        array[row["row"]] = values
        _rehash_tactile(root)

    return corrupt


def _bend_beyond_the_range(values: np.ndarray, names: list[str]) -> None:
    values[10, names.index("index_j2")] = 2.5  # the range ends at 1.135


def _uncouple(values: np.ndarray, names: list[str]) -> None:
    values[10, names.index("middle_j3")] = values[10, names.index("middle_j2")] + 0.1


def _beyond_the_force_limit(values: np.ndarray, names: list[str]) -> None:
    values[20, 0] = 2 * np.abs(values).max() + 1.0  # beyond any level's share of the limit


def _set_taxel(value: float) -> Callable[[np.ndarray, list[str]], None]:
    def edit(values: np.ndarray, names: list[str]) -> None:
        values[30, 5] = value

    return edit


def _card_with_another_trial_count(root: Path) -> None:
    """data_card.md stating one trial more than the release holds (summary line), rehashed."""
    path = root / "data_card.md"
    text = path.read_text()
    number = re.search(r"^(\d+) visual-tactile grasp trials", text, re.M)[1]
    path.write_text(text.replace(f"{number} visual-tactile", f"{int(number) + 1} visual-tactile"))
    _rehash_tactile(root)


def _truncate_a_mesh(root: Path) -> None:
    mesh = sorted((root / "meshes").glob("*/mesh.obj"))[0]
    mesh.write_bytes(mesh.read_bytes()[:200])
    _rehash_tactile(root)


# (kind, corruption, check that must fail, words its message must hold)
def _hand_without_fingers(root: Path) -> None:
    path = root / "hand" / "hand.json"
    metadata = json.loads(path.read_text())
    del metadata["fingers"]
    path.write_text(json.dumps(metadata))
    _rehash_tactile(root)


def _edit_params_file(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        path = root / "tactile_params.json"
        payload = json.loads(path.read_text())
        edit(payload)
        path.write_text(json.dumps(payload))
        _rehash_tactile(root)

    return corrupt


def _longer_lift(payload: dict) -> None:
    payload["protocol"]["lift_height_m"] *= 2  # the labels' protocol, its hash left as it was


def _unknown_solver(payload: dict) -> None:
    payload["params"]["solver"] = "fast"


def _trials_without_page_checksums(root: Path) -> None:
    """trials.parquet rewritten as it was, by a plain ``pq.write_table`` (no page CRCs)."""
    from graspdata.tactile import layout

    path = root / layout.TRIALS_TABLE
    pq.write_table(pq.read_table(path), path, compression="zstd")
    _rehash_tactile(root)


def _tactile_config_protocol(root: Path) -> None:
    """pipeline_config.tactile.protocol says a 0.7 s hold (its sha256 recomputed); the
    release's tactile_params.json holds the 0.5 s it was run with."""
    from graspdata.tactile import layout

    path = root / layout.MANIFEST
    manifest = json.loads(path.read_text())
    manifest["pipeline_config"]["tactile"]["protocol"]["hold_s"] = 0.7
    manifest["pipeline_config_sha256"] = sha256_json(manifest["pipeline_config"])
    path.write_bytes(manifest_bytes(manifest))
    _rehash_tactile(root)


def _add_file(relpath: str, data: Callable[[Path], bytes]) -> Callable[[Path], None]:
    """A file no writer writes, listed with its hash."""

    def corrupt(root: Path) -> None:
        (root / relpath).parent.mkdir(parents=True, exist_ok=True)
        (root / relpath).write_bytes(data(root))
        _rehash_tactile(root)

    return corrupt


def _object_array(_root: Path) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.array([{"slip": 1.0}], dtype=object), allow_pickle=True)
    return buffer.getvalue()


def _extra_zarr_array(root: Path) -> None:
    """trials.zarr with an array the layout lacks, listed with its hashes."""
    from graspdata.tactile import layout

    group = zarr.open_group(root / layout.TRIALS_ZARR, mode="r+")
    group.create_array("labels", shape=(2,), dtype="int32")[:] = [0, 1]
    _rehash_tactile(root)


TACTILE_CASES = [
    (
        "tactile_params.json not the tactile section's",
        _tactile_config_protocol,
        "assets",
        "tactile_params.json: protocol.hold_s 0.5, the config gives 0.7 (overridden)",
    ),
    (
        "trials.parquet rewritten without page checksums",
        _trials_without_page_checksums,
        "checksums",
        "trials.parquet: Parquet pages without CRC32 checksums",
    ),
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
    (
        "a split that is not stratified",
        _trials_table(_swap_with_a_test_failure(True)),
        "split",
        "successes",
    ),
    (
        "two failures that trade splits (counts kept)",
        _trials_table(_swap_with_a_test_failure(False)),
        "split",
        "the split rule (seed",
    ),
    ("a slip onset deleted", _trials_table(_drop_an_onset), "labels", "slip"),
    ("a wrong failure reason", _trials_table(_other_reason), "labels", "failure_reason not_lifted"),
    ("a truncated recording", _zero_the_end_of_a_success, "labels", "final_rise_m"),
    (
        "a joint angle beyond the hand's range",
        _edit_sequence("joints", _bend_beyond_the_range),
        "joint-limits",
        "joints: index_j2 at 2.5 rad, outside [",
    ),
    (
        "a coupled joint apart from its leader",
        _edit_sequence("joints", _uncouple),
        "joint-limits",
        "joints: middle_j3 != 1 × middle_j2 (tolerance 0.01 rad) in trial ",
    ),
    (
        "an actuator force beyond its force level's limit",
        _edit_sequence("actuator_force", _beyond_the_force_limit),
        "actuator-forces",
        "beyond its limit",
    ),
    (
        "a negative taxel force",
        _edit_sequence("tactile", _set_taxel(-0.5)),
        "finite-values",
        "has negative forces",
    ),
    (
        "a NaN taxel",
        _edit_sequence("tactile", _set_taxel(float("nan"))),
        "finite-values",
        "tactile of ",
    ),
    (
        "a data card with one trial more",
        _card_with_another_trial_count,
        "card-figures",
        "data_card.md: summary: the card states (109, dlr_hit_2, 2, ",
    ),
    ("a truncated visual mesh", _truncate_a_mesh, "assets", "mesh.obj"),
    ("hand.json without its fingers", _hand_without_fingers, "assets", "fingers: Field required"),
    (
        "a protocol edited under its hash",
        _edit_params_file(_longer_lift),
        "assets",
        "tactile_params.json: the protocol object does not match protocol_sha256",
    ),
    (
        "a NumPy object array beside the arrays",
        _add_file("trials.zarr/slips.npy", _object_array),
        "file-kinds",
        "trials.zarr/slips.npy: a pickle-like file (.npy)",
    ),
    (
        "an array the layout lacks",
        _extra_zarr_array,
        "file-kinds",
        "trials.zarr/labels/zarr.json: no visual-tactile release holds such a file (trials.zarr/ "
        "holds trials.zarr/zarr.json, trials.zarr/tactile/zarr.json, trials.zarr/tactile/c/N/N/N",
    ),
    (
        "a script in the hand folder",
        _add_file("hand/run.py", lambda root: b"import os\n"),
        "file-kinds",
        "hand/run.py: not a file of the hand folder",
    ),
    (
        "a solver MuJoCo does not have",
        _edit_params_file(_unknown_solver),
        "assets",
        "'fast' is not one of",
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
