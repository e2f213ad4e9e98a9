"""Corruptions a careless script leaves behind: edit a release, then recompute its hashes.

Every file hash in the manifest is right again, so only the content checks can catch
each of these. Each must fail ``graspdata check`` with a message that names the problem
and the place (the file, and the object or grasp where there is one). Grasp releases
here; the visual-tactile kind in ``tests/tactile/test_hash_consistent_corruptions.py``.
"""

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
from graspdata.release.grasp_files import parquet_options
from graspdata.release.integrity import PARQUET_READ, PARQUET_WRITE, zarr_chunk_codecs
from graspdata.stream import ReleaseFormatError, open_release
from graspdata.trial_params import sim_params_from_json
from tests.release.corrupt import (
    PART,
    load_manifest,
    object_row_group,
    replace_column,
    rewrite_row_group,
    save_manifest,
)
from tests.release.synthetic import FAILURE_REASONS

OBJECT = "mesh_boxes_small_box"


def _edit_grasps(column: str, edit: Callable[[list], None]) -> Callable[[Path], None]:
    """Change ``column`` of OBJECT's train row group with ``edit(values)``, then rehash."""

    def corrupt(root: Path) -> None:
        def change(table: pa.Table) -> pa.Table:
            values = table.column(column).to_pylist()
            edit(values)
            return replace_column(table, column, values)

        rewrite_row_group(root, object_row_group(root, OBJECT), change)

    return corrupt


def _edit_row(row: int, values: dict[str, object]) -> Callable[[Path], None]:
    """Set several columns of row ``row`` of OBJECT's train row group, then rehash."""

    def corrupt(root: Path) -> None:
        def change(table: pa.Table) -> pa.Table:
            for column, value in values.items():
                column_values = table.column(column).to_pylist()
                column_values[row] = value(column_values[row]) if callable(value) else value
                table = replace_column(table, column, column_values)
            return table

        rewrite_row_group(root, object_row_group(root, OBJECT), change)

    return corrupt


def _set_item(row: int, item: int, value: object) -> Callable[[list], None]:
    def edit(values: list) -> None:
        values[row][item] = value

    return edit


def _set_row(row: int, value: object) -> Callable[[list], None]:
    def edit(values: list) -> None:
        values[row] = value

    return edit


def _edit_objects(column: str, edit: Callable[[list], None]) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        path = root / "objects.parquet"
        table = pq.read_table(path)
        values = table.column(column).to_pylist()
        edit(values)
        pq.write_table(replace_column(table, column, values), path, **PARQUET_WRITE)
        save_manifest(root, load_manifest(root))

    return corrupt


def _objects_without_page_checksums(root: Path) -> None:
    """objects.parquet rewritten as it was, by a plain ``pq.write_table`` (no page CRCs)."""
    path = root / "objects.parquet"
    pq.write_table(pq.read_table(path), path, compression="zstd")
    save_manifest(root, load_manifest(root))


def _later_row_groups_without_page_checksums(root: Path) -> None:
    """The part's row groups after the first replaced by the same row groups written without
    page CRCs, as a tool that copies row groups from another file leaves them: each column
    chunk of a copy without checksums overwrites the original's at its offset (the original
    is the longer by the CRCs; zeros fill the rest), so the footer, and every value read,
    stay the same."""
    path = root / PART
    table = pq.read_table(path)
    original = pq.ParquetFile(path).metadata
    plain = root / "plain.parquet"
    groups = [pq.ParquetFile(path).read_row_group(i) for i in range(original.num_row_groups)]
    options = {**parquet_options(table.schema), "write_page_checksum": False}
    with pq.ParquetWriter(plain, table.schema, **options) as writer:
        for group in groups:
            writer.write_table(group, row_group_size=max(group.num_rows, 1))
    copied, data = pq.ParquetFile(plain).metadata, bytearray(path.read_bytes())
    plain_data = plain.read_bytes()
    plain.unlink()

    def start(column: pq.ColumnChunkMetaData) -> int:
        offset = column.data_page_offset
        if column.has_dictionary_page and column.dictionary_page_offset:
            offset = min(offset, column.dictionary_page_offset)
        return offset

    assert original.num_row_groups > 1
    for group in range(1, original.num_row_groups):
        for index in range(original.num_columns):
            ours, theirs = (
                original.row_group(group).column(index),
                copied.row_group(group).column(index),
            )
            chunk = plain_data[start(theirs) : start(theirs) + theirs.total_compressed_size]
            size = ours.total_compressed_size
            assert len(chunk) < size
            data[start(ours) : start(ours) + size] = chunk + bytes(size - len(chunk))
    path.write_bytes(bytes(data))
    assert pq.read_table(path, **PARQUET_READ).equals(table)  # reads as before
    save_manifest(root, load_manifest(root))


def _cloud_without_crc32c(root: Path) -> None:
    """clouds.zarr/points rewritten with the same values and chunks, Blosc only."""
    group = zarr.open_group(root / "clouds.zarr", mode="r+")
    source = group["points"]
    values, chunks, attrs = source[:], source.chunks, dict(source.attrs)
    (blosc, _) = zarr_chunk_codecs()
    del group["points"]
    array = group.create_array(
        "points", shape=values.shape, chunks=chunks, dtype=values.dtype, compressors=[blosc]
    )
    array[:] = values
    array.attrs.update(attrs)
    save_manifest(root, load_manifest(root))


def _edit_object(column: str, value: object, object_id: str = OBJECT) -> Callable[[Path], None]:
    """Set ``column`` of ``object_id``'s objects.parquet row (a callable: of its value)."""

    def corrupt(root: Path) -> None:
        ids = pq.read_table(root / "objects.parquet").column("object_id").to_pylist()
        row = ids.index(object_id)

        def edit(values: list) -> None:
            values[row] = value(values[row]) if callable(value) else value

        _edit_objects(column, edit)(root)

    return corrupt


def _edit_card(pattern: str, replace: Callable[[re.Match], str]) -> Callable[[Path], None]:
    """data_card.md with the first match of ``pattern`` (per line) replaced, then rehash: a
    card edited by hand, or one left from another build."""

    def corrupt(root: Path) -> None:
        path = root / "data_card.md"
        text, number = re.subn(pattern, replace, path.read_text(), count=1, flags=re.M)
        assert number == 1, pattern
        path.write_text(text)
        save_manifest(root, load_manifest(root))

    return corrupt


def _one_more(match: re.Match) -> str:
    return f"{match[1]}{int(match[2]) + 1}{match[3]}"


def _edit_manifest(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def corrupt(root: Path) -> None:
        manifest = load_manifest(root)
        edit(manifest)
        save_manifest(root, manifest)

    return corrupt


def _edit_cloud(root: Path) -> None:
    points = zarr.open_array(root / "clouds.zarr" / "points", mode="r+")
    points[0, 0, 0] = np.nan
    save_manifest(root, load_manifest(root))


def _extra_cloud_array(root: Path) -> None:
    group = zarr.open_group(root / "clouds.zarr", mode="r+")
    group.create_array("labels", shape=(2,), dtype="int32")[:] = [0, 1]
    save_manifest(root, load_manifest(root))


def _clouds_as_zarr_v2(root: Path) -> None:
    """The same arrays, chunks and attributes, written as Zarr format 2."""
    path = root / "clouds.zarr"
    source = zarr.open_group(path, mode="r")
    arrays = {name: (source[name][:], source[name].chunks) for name in source.array_keys()}
    attrs = dict(source.attrs)
    shutil.rmtree(path)
    group = zarr.open_group(path, mode="w", zarr_format=2)
    group.attrs.update(attrs)
    for name, (values, chunks) in arrays.items():
        group.create_array(name, shape=values.shape, chunks=chunks, dtype=values.dtype)[:] = values
    save_manifest(root, load_manifest(root))


def _mesh_of_another_object(root: Path) -> None:
    """OBJECT's mesh.obj replaced by another kept object's (a closed mesh all the same)."""
    other = next(o for o in load_manifest(root)["experience_order"] if o != OBJECT)
    shutil.copyfile(root / "meshes" / other / "mesh.obj", root / "meshes" / OBJECT / "mesh.obj")
    save_manifest(root, load_manifest(root))


def _truncate_asset(name: str) -> Callable[[Path], None]:
    """Cut OBJECT's ``name`` (a hull, the visual mesh) to 100 bytes, then rehash."""

    def corrupt(root: Path) -> None:
        path = sorted((root / "meshes" / OBJECT).glob(name))[0]
        path.write_bytes(path.read_bytes()[:100])
        save_manifest(root, load_manifest(root))

    return corrupt


def _edit_mjcf(edit: Callable[[str], str]) -> Callable[[Path], None]:
    """Rewrite OBJECT's object.xml with ``edit(text)``, then rehash."""

    def corrupt(root: Path) -> None:
        path = root / "meshes" / OBJECT / "object.xml"
        path.write_text(edit(path.read_text()))
        save_manifest(root, load_manifest(root))

    return corrupt


def _heavier(text: str) -> str:
    return re.sub(r'mass="([0-9.e-]+)"', lambda m: f'mass="{float(m[1]) * 1000:.9g}"', text)


def _without_collision_geoms(text: str) -> str:
    return re.sub(r'\s*<geom class="object_collision"[^>]*/>', "", text)


def _edit_hand_file(name: str, edit: Callable[[dict], None] | None) -> Callable[[Path], None]:
    """Change (None: delete) the shipped hand folder's JSON file ``name``, then rehash."""

    def corrupt(root: Path) -> None:
        path = root / "hand" / name
        if edit is None:
            path.unlink()
        else:
            data = json.loads(path.read_text())
            edit(data)
            path.write_text(json.dumps(data))
        save_manifest(root, load_manifest(root))

    return corrupt


def _drop_a_setting(root: Path) -> None:
    """trial_params.json without its integrator, its own hash recomputed, then rehash."""
    path = root / "trial_params.json"
    payload = json.loads(path.read_text())
    del payload["params"]["integrator"]
    payload["params_sha256"] = sha256_json(payload["params"])
    path.write_text(json.dumps(payload))
    save_manifest(root, load_manifest(root))


def _trial_params_not_the_configs(root: Path) -> None:
    """trial_params.json's friction changed and its hash put everywhere it is named (the
    file, the manifest, every grasp), while pipeline_config.simulate.params keeps the
    defaults (the fixture's config has no simulate section: the quickstart's, recorded)."""
    path = root / "trial_params.json"
    payload = json.loads(path.read_text())
    payload["params"]["friction"] = [1.5, 0.005, 0.0001]
    payload["params_sha256"] = sim_params_from_json(json.dumps(payload["params"])).params_hash()
    path.write_text(json.dumps(payload))
    for part in load_manifest(root)["layout"]["grasps"]:
        for group in range(pq.ParquetFile(root / part).metadata.num_row_groups):

            def change(table: pa.Table) -> pa.Table:
                return replace_column(
                    table, "params_sha256", [payload["params_sha256"]] * table.num_rows
                )

            rewrite_row_group(root, group, change, part)
    manifest = load_manifest(root)
    manifest["simulation"]["params_sha256"] = payload["params_sha256"]
    manifest["pipeline_config"]["simulate"] = {"audit_trials": 0, "params": {}, "penetration": True}
    manifest["pipeline_config_sha256"] = sha256_json(manifest["pipeline_config"])
    save_manifest(root, manifest)


def _add_file(relpath: str, data: bytes | Callable[[Path], bytes], mode: int = 0o644):
    """A file no writer writes, put at ``relpath`` (``data``: its bytes, or made from the
    release) and listed with its hash, as a script that "adds notes" to a release leaves it."""

    def corrupt(root: Path) -> None:
        path = root / relpath
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data(root) if callable(data) else data)
        path.chmod(mode)
        save_manifest(root, load_manifest(root))

    return corrupt


def _pickled(_root: Path) -> bytes:
    import pickle

    return pickle.dumps({"note": "grasps look fine"})


def _object_array(_root: Path) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    return buffer.getvalue()


SCRIPT = b"#!/bin/sh\necho patched\n"


def _audited(audit_trials: int, n_trials: int, n_grasps: int) -> Callable[[dict], None]:
    """The manifest of a run that audited ``audit_trials`` (its simulate section recorded,
    the fixture's trial settings) with a label audit of ``n_trials`` and a hold test of
    ``n_grasps``, every count and fraction consistent."""

    def edit(manifest: dict) -> None:
        simulate = {"audit_trials": audit_trials, "params": {"check_every_steps": 7}}
        manifest["pipeline_config"]["simulate"] = {**simulate, "penetration": True}
        manifest["pipeline_config_sha256"] = sha256_json(manifest["pipeline_config"])
        timestep = manifest["simulation"].get("label_audit", {}).get("nominal_timestep_s")
        agree, held = n_trials - 1, n_grasps - 1
        manifest["simulation"]["label_audit"] = {
            "n_trials": n_trials,
            "n_success_agree": agree,
            "n_label_agree": agree,
            "agreement_fraction": agree / n_trials,
            "success_agreement_fraction": agree / n_trials,
            "nominal_timestep_s": timestep,
            "audit_timestep_s": None if timestep is None else timestep / 2,
            "seed": 3,
            "hold": {
                "duration_s": 1.0,
                "n_grasps": n_grasps,
                "n_held_palm_down": held,
                "n_held_palm_up": held,
                "held_fraction_palm_down": held / n_grasps,
                "held_fraction_palm_up": held / n_grasps,
            },
        }

    return edit


def _bump_count(manifest: dict) -> None:
    manifest["counts"]["grasps"]["train"] += 1


def _swap_order(manifest: dict) -> None:
    order = manifest["experience_order"]
    order[0], order[1] = order[1], order[0]


def _rename_joint(manifest: dict) -> None:
    manifest["hand"]["joint_names"][0] = "thumb_jX"


def _grow_limit(manifest: dict) -> None:
    manifest["hand"]["joint_upper_rad"][5] = 3.0  # the model says 1.4835


def _swap_train_and_test(root: Path) -> None:
    """OBJECT's first train grasp and first test grasp trade splits: every count kept."""
    file = pq.ParquetFile(root / PART)
    groups = [file.read_row_group(i) for i in range(file.metadata.num_row_groups)]
    train, test = object_row_group(root, OBJECT, "train"), object_row_group(root, OBJECT, "test")
    a, b = groups[train].slice(0, 1), groups[test].slice(0, 1)
    moved_a = replace_column(a, "split", ["test"])
    moved_b = replace_column(b, "split", ["train"])
    groups[train] = pa.concat_tables([groups[train].slice(1), moved_b])
    groups[test] = pa.concat_tables([groups[test].slice(1), moved_a])
    for i in (train, test):
        groups[i] = groups[i].sort_by("candidate_index")
    _write_groups(root, groups)


def _leak_train_into_test(root: Path) -> None:
    """OBJECT's first test grasp replaced by a copy of a train grasp (its id, index kept)."""
    file = pq.ParquetFile(root / PART)
    groups = [file.read_row_group(i) for i in range(file.metadata.num_row_groups)]
    train, test = object_row_group(root, OBJECT, "train"), object_row_group(root, OBJECT, "test")
    copy = groups[train].slice(0, 1)
    original = groups[test].slice(0, 1)
    for column in ("grasp_id", "candidate_index", "split"):
        copy = replace_column(copy, column, original.column(column).to_pylist())
    groups[test] = pa.concat_tables([copy, groups[test].slice(1)])
    _write_groups(root, groups)


def _write_groups(root: Path, groups: list[pa.Table]) -> None:
    from graspdata.release.grasp_files import parquet_options

    schema = groups[0].schema
    with pq.ParquetWriter(root / PART, schema, **parquet_options(schema)) as writer:
        for table in groups:
            writer.write_table(table, row_group_size=max(table.num_rows, 1))
    save_manifest(root, load_manifest(root))


def _zero_config_sha(manifest: dict) -> None:
    manifest["pipeline_config_sha256"] = "0" * 64


def _claim_sorted_by_yield(manifest: dict) -> None:
    manifest["order"] = {"mode": "sorted", "column": "yield", "descending": False, "seed": None}


def _claim_shuffle(manifest: dict) -> None:
    manifest["order"] = {"mode": "shuffle", "column": None, "descending": False, "seed": 1}


def _raise_filter(manifest: dict) -> None:
    manifest["filter"]["min_successes"] = 30


def _raise_filter_everywhere(manifest: dict) -> None:
    """min_successes 30 in the manifest and its config (hash recomputed): only the objects'
    counts can show that the filter did not keep them."""
    for block in (manifest["filter"], manifest["pipeline_config"]["filter"]):
        block["min_successes"] = 30
    manifest["pipeline_config_sha256"] = sha256_json(manifest["pipeline_config"])


def _rename_release(manifest: dict) -> None:
    manifest["name"] = "other"


def _other_split_seed(manifest: dict) -> None:
    manifest["split"]["seed"] += 1


def _duplicate_grasp(values: list) -> None:
    values[1] = values[0]


def _shrink_train(values: list) -> None:
    values[0] = values[0] - 1


# (kind, corruption, check that must fail, words its message must hold, names a grasp)
CASES: list[tuple[str, Callable[[Path], None], str, str, bool]] = [
    (
        "another object's mesh",
        _mesh_of_another_object,
        "assets",
        f"object {OBJECT}: extents [",
        False,
    ),
    (
        "trial_params.json not the simulate section's",
        _trial_params_not_the_configs,
        "manifest-config",
        "trial_params.json: params.friction [1.5, 0.005, 0.0001], the config gives "
        "[0.8, 0.005, 0.0001] (default)",
        False,
    ),
    (
        "objects.parquet rewritten without page checksums",
        _objects_without_page_checksums,
        "checksums",
        "objects.parquet: Parquet pages without CRC32 checksums",
        False,
    ),
    (
        "a part's later row groups without page checksums",
        _later_row_groups_without_page_checksums,
        "checksums",
        f"{PART}: Parquet pages without CRC32 checksums (columns ['grasp_id', 'object_id', "
        "'split']…; row groups [1, 2, 3, 4, 5]…)",
        False,
    ),
    (
        "a cloud array rewritten without crc32c",
        _cloud_without_crc32c,
        "checksums",
        "clouds.zarr/points/zarr.json: Zarr array without the crc32c codec",
        False,
    ),
    (
        "null inside joint_angles",
        _edit_grasps("joint_angles", _set_item(0, 2, None)),
        "table-schemas",
        "joint_angles has a null item",
        True,
    ),
    (
        "null inside the wrist quaternion",
        _edit_grasps("wrist_quaternion_wxyz", _set_item(1, 0, None)),
        "table-schemas",
        "wrist_quaternion_wxyz has a null item",
        True,
    ),
    (
        "null inside the pre-grasp translation",
        _edit_grasps("pregrasp_wrist_translation", _set_item(0, 1, None)),
        "table-schemas",
        "pregrasp_wrist_translation has a null item",
        True,
    ),
    (
        "null inside the closing target",
        _edit_grasps("target_joint_angles", _set_item(2, 7, None)),
        "table-schemas",
        "target_joint_angles has a null item",
        True,
    ),
    (
        "a success without its settled θ",
        _edit_grasps("joint_angles", _set_row(0, None)),
        "outcomes",
        "joint_angles is null for this outcome",
        True,
    ),
    (
        "NaN in a translation",
        _edit_grasps("wrist_translation", _set_item(0, 0, float("nan"))),
        "finite-values",
        "wrist_translation is NaN or Inf",
        True,
    ),
    (
        "a non-unit quaternion",
        _edit_grasps("wrist_quaternion_wxyz", _set_row(0, [0.5, 0.5, 0.0, 0.0])),
        "quaternions",
        "",
        True,
    ),
    (
        "a joint beyond its limit",
        _edit_grasps("joint_angles", _set_item(0, 5, 2.5)),
        "joint-limits",
        "index_j1 outside",
        True,
    ),
    (
        "a success that drifted past the drop threshold while shaking",
        _edit_grasps("object_drift_shake_m", _set_row(0, 0.5)),
        "outcomes",
        "success with object_drift_shake_m above trial_params drop_translation_m 0.02",
        True,
    ),
    (
        "a success that turned past the drop threshold under gravity",
        _edit_grasps("object_drift_gravity_rad", _set_row(0, 3.0)),
        "outcomes",
        "object_drift_gravity_rad above trial_params drop_rotation_rad 0.2618",
        True,
    ),
    (
        "fewer contacts than the fingers' counts",
        _edit_row(0, {"n_contacts": 0, "contacts_per_finger": lambda c: [1] * len(c)}),
        "outcomes",
        "n_contacts is below the sum of contacts_per_finger",
        True,
    ),
    (
        "a success that touches nothing",
        _edit_row(
            0,
            {
                "n_contacts": 0,
                "contacts_per_finger": lambda c: [0] * len(c),
                "object_drift_close_m": 0.0,
                "object_drift_close_rad": 0.0,
            },
        ),
        "outcomes",
        "success without any contact",
        True,
    ),
    (
        "a penetration deeper than the object",
        _edit_grasps("penetration_depth_m", _set_row(0, 5.0)),
        "outcomes",
        "penetration_depth_m deeper than half the object's largest extent",
        True,
    ),
    (
        "a grasp id that is not its object's and candidate's",
        _edit_grasps("grasp_id", _set_row(0, f"{OBJECT}-999999")),
        "table-schemas",
        "grasp_id is not <object_id>-<candidate_index:06d>",
        True,
    ),
    (
        "a grasp id twice",
        _edit_grasps("grasp_id", _duplicate_grasp),
        "split-unique",
        "",
        True,
    ),
    (
        "a train and a test grasp that trade splits (counts kept)",
        _swap_train_and_test,
        "split-rule",
        "the split rule (seed 3, assign_splits) puts it in",
        True,
    ),
    (
        "a test grasp that repeats a train grasp",
        _leak_train_into_test,
        "split-unique",
        "the same candidate (pre-grasp pose and closing target) across splits train and test",
        True,
    ),
    (
        "the manifest's split seed",
        _edit_manifest(_other_split_seed),
        "split-rule",
        "the split rule (seed 4, assign_splits)",
        False,
    ),
    (
        "a pipeline_config_sha256 that is not pipeline_config's",
        _edit_manifest(_zero_config_sha),
        "manifest-identity",
        "pipeline_config_sha256 000000000000… is not the sha256 of pipeline_config",
        False,
    ),
    (
        "an order rule the config does not give",
        _edit_manifest(_claim_sorted_by_yield),
        "manifest-config",
        "pipeline_config.release.order (pipeline seed 3) gives {'mode': 'listed'",
        False,
    ),
    (
        "a shuffle seed the config does not give",
        _edit_manifest(_claim_shuffle),
        "manifest-config",
        "'seed': 1}, pipeline_config.release.order",
        False,
    ),
    (
        "a filter the config does not give",
        _edit_manifest(_raise_filter),
        "manifest-config",
        "filter {'min_successes': 30, 'min_yield': 0.0}, pipeline_config.filter gives",
        False,
    ),
    (
        "a release name the config does not give",
        _edit_manifest(_rename_release),
        "manifest-config",
        "name 'other', pipeline_config gives 'testset'",
        False,
    ),
    (
        "null inside an object's extents",
        _edit_objects("extents_m", _set_item(0, 1, None)),
        "table-schemas",
        "extents_m/1: None is not of type 'number'",
        False,
    ),
    (
        "an object's split size",
        _edit_objects("n_train", _shrink_train),
        "counts",
        "n_train/n_val/n_test",
        False,
    ),
    ("the manifest's grasp count", _edit_manifest(_bump_count), "counts", "counts.grasps", False),
    (
        "an object's success count that is not its released successes",
        _edit_object("n_success", lambda n: n - 1),
        "counts",
        "successes released",
        False,
    ),
    (
        "an object's yield that is not its successes / candidates",
        _edit_object("yield", 0.9),
        "filter-rule",
        "yield 0.9, n_success / n_candidates = ",
        False,
    ),
    (
        "more successes than candidates",
        _edit_object("n_candidates", 3),
        "filter-rule",
        "> n_candidates 3",
        False,
    ),
    (
        "a rejected object kept",
        _edit_object("status", "rejected"),
        "filter-rule",
        "kept, but the filter (min_successes 1, min_yield 0) on status 'rejected'",
        False,
    ),
    (
        "a kept object below the filter's min_successes (the filter raised, its config too)",
        _edit_manifest(_raise_filter_everywhere),
        "filter-rule",
        "drops it (too_few_successes)",
        False,
    ),
    (
        "an object's point count that is not its cloud's",
        _edit_object("n_points", 7),
        "counts",
        "n_points 7, the clouds hold",
        False,
    ),
    (
        "the experience order",
        _edit_manifest(_swap_order),
        "experience-order",
        "",
        False,
    ),
    (
        "a joint name of the hand block",
        _edit_manifest(_rename_joint),
        "assets",
        "joints ['thumb_jX'] of manifest hand.joint_names are not in the model",
        False,
    ),
    (
        "a joint limit of the hand block",
        _edit_manifest(_grow_limit),
        "assets",
        "index_j1",
        False,
    ),
    ("NaN in a cloud", _edit_cloud, "finite-values", "clouds.zarr", False),
    ("an array the layout lacks", _extra_cloud_array, "clouds", "holds ['labels']", False),
    ("clouds in Zarr format 2", _clouds_as_zarr_v2, "clouds", "Zarr format 2", False),
    ("a truncated collision hull", _truncate_asset("hull_*.stl"), "assets", "cannot load", False),
    ("a truncated visual mesh", _truncate_asset("mesh.obj"), "assets", "mesh.obj", False),
    (
        "an object MJCF 1000 times heavier than mass_kg",
        _edit_mjcf(_heavier),
        "assets",
        f"meshes/{OBJECT}/object.xml: object {OBJECT}: mass ",
        False,
    ),
    (
        "an object MJCF without its collision geoms",
        _edit_mjcf(_without_collision_geoms),
        "assets",
        "no geom collides",
        False,
    ),
    (
        "hand.json without its palm site",
        _edit_hand_file("hand.json", lambda data: data.pop("palm_site")),
        "assets",
        "hand/hand.json: the hand folder does not load: hand.json: not a valid hand.json: "
        "palm_site: Field required",
        False,
    ),
    (
        "grasp_roles.json with a role entry of two items",
        _edit_hand_file(
            "grasp_roles.json", lambda data: data["joints"]["index"]["spread"][0].pop()
        ),
        "assets",
        "grasp_roles.json: joints.index.spread.0",
        False,
    ),
    (
        "hand.json deleted",
        _edit_hand_file("hand.json", None),
        "assets",
        "hand/hand.json: the hand folder does not load: FileNotFoundError",
        False,
    ),
    (
        "trial settings without one of them",
        _drop_a_setting,
        "hand",
        "trial_params.json: 'integrator' is a required property",
        False,
    ),
    (
        "a data card with one more grasp than the release",
        _edit_card(r"^()(\d+)( grasps of the )", _one_more),
        "card-figures",
        "data_card.md: summary: grasps, hand, objects kept and simulated: the card states (",
        False,
    ),
    (
        "a data card of another train split",
        _edit_card(r"^(\| train \| )(\d+)( \|)", _one_more),
        "card-figures",
        "data_card.md: grasps per split table: rows (train, ",
        False,
    ),
    (
        "a data card of an earlier format",
        _edit_card(r"^(- Release layout format )(\S+)(\.)$", lambda m: f"{m[1]}3.1.0{m[3]}"),
        "card-figures",
        "data_card.md: format version: the card states 3.1.0, the manifest 3.2.0",
        False,
    ),
    (
        "a data card with one failure more of a reason (its unreleased trials included)",
        _edit_card(rf"^(\| (?:{'|'.join(FAILURE_REASONS)}) \| )(\d+)( \|)$", _one_more),
        "card-figures",
        "data_card.md: failure reasons table (section '### Failure reasons (all trials of kept "
        "objects)'): its rows sum to ",
        False,
    ),
    (
        "a failure reason row of no count",
        _edit_card(
            rf"^(\| (?:{'|'.join(FAILURE_REASONS)}) \| )(\d+)( \|)$",
            lambda m: f"{m[1]}many{m[3]}",
        ),
        "card-figures",
        "is not one it sums",
        False,
    ),
    (
        "a label audit of fewer trials than its config's audit_trials",
        _edit_manifest(_audited(20, 19, 20)),
        "label-audit",
        "n_trials 19, but the audit samples min(pipeline_config.simulate.audit_trials 20, the "
        "110 trials",
        False,
    ),
    (
        "a pickle listed beside the tables",
        _add_file("notes.pkl", _pickled),
        "file-kinds",
        "notes.pkl: a pickle-like file (.pkl): loading one can run code",
        False,
    ),
    (
        "a NumPy object array in an object folder",
        _add_file(f"meshes/{OBJECT}/cloud.npy", _object_array),
        "file-kinds",
        f"meshes/{OBJECT}/cloud.npy: a pickle-like file (.npy)",
        False,
    ),
    (
        "a Parquet file among the parts that is not a part (a glob reads it as grasps)",
        _add_file("grasps/extra.parquet", lambda root: (root / PART).read_bytes()),
        "file-kinds",
        "grasps/extra.parquet: no grasps release holds such a file (grasps/ holds "
        "grasps/part-NNNNN.parquet)",
        False,
    ),
    (
        "an executable script at the top",
        _add_file("install.sh", SCRIPT, 0o755),
        "file-kinds",
        "install.sh: no grasps release holds such a file (it holds objects.parquet, grasps/",
        False,
    ),
    (
        "a script in the hand folder",
        _add_file("hand/setup.sh", SCRIPT, 0o755),
        "file-kinds",
        "hand/setup.sh: not a file of the hand folder: a hand folder holds its MJCF, the files "
        "it loads, and files of type json, md",
        False,
    ),
    (
        "a pickle in the hand folder",
        _add_file("hand/poses.pickle", _pickled),
        "file-kinds",
        "hand/poses.pickle: a pickle-like file (.pickle)",
        False,
    ),
    (
        "a file in a subfolder of an object folder",
        _add_file(f"meshes/{OBJECT}/old/mesh.obj", lambda root: b"v 0 0 0\n"),
        "file-kinds",
        f"meshes/{OBJECT}/old/mesh.obj: no grasps release holds such a file (meshes/ holds "
        "meshes/<id>/mesh.obj",
        False,
    ),
    (
        "a plot the card writer does not draw",
        _add_file(
            "plots/extra.png", lambda root: (root / "plots/penetration_depth.png").read_bytes()
        ),
        "file-kinds",
        "plots/extra.png: no grasps release holds such a file",
        False,
    ),
    (
        "hand.json of another version",
        _edit_hand_file("hand.json", lambda data: data.update(version="9.9.9")),
        "assets",
        "the manifest names 'dlr_hit_2'",
        False,
    ),
]


@pytest.mark.parametrize(("kind", "corrupt", "check", "words", "names_grasp"), CASES)
def test_a_rehashed_corruption_fails_the_check_by_name(
    release, tmp_path, kind, corrupt, check, words, names_grasp
):
    root = Path(shutil.copytree(release, tmp_path / "release"))
    corrupt(root)
    report = check_release(root)
    assert not report.problems_of("file-hashes"), "the corruption must be hash-consistent"
    problems = report.problems_of(check)
    assert problems, f"{kind}: {check} passed; report: {report.lines()}"
    assert any(words in str(p) for p in problems), [str(p) for p in problems]
    if names_grasp:
        assert any(p.grasp_id and p.grasp_id.startswith(OBJECT) for p in problems)
        assert any(p.file == PART for p in problems)


def test_an_unlisted_pickle_is_named_by_both_checks(release, tmp_path):
    root = Path(shutil.copytree(release, tmp_path / "release"))
    (root / "hand" / "cache.pkl").write_bytes(_pickled(root))
    report = check_release(root)
    assert [str(p) for p in report.problems_of("unlisted-files")] == [
        "hand/cache.pkl: present but not listed in manifest.json"
    ]
    assert [str(p) for p in report.problems_of("file-kinds")] == [
        "hand/cache.pkl: a pickle-like file (.pkl): loading one can run code, and no grasps "
        "release holds one"
    ]


def test_a_hand_folder_of_a_users_own_kinds_of_file_passes(release, tmp_path):
    """A user's hand folder may hold notes, a license, meshes and textures beside its MJCF."""
    root = Path(shutil.copytree(release, tmp_path / "release"))
    for relpath in ("hand/LICENSE", "hand/NOTES.txt", "hand/assets/pad.STL", "hand/assets/a.mtl"):
        (root / relpath).parent.mkdir(parents=True, exist_ok=True)
        (root / relpath).write_text("x\n")
    save_manifest(root, load_manifest(root))
    assert check_release(root).status("file-kinds") == "passed"


def _rename(manifest: dict) -> None:
    manifest["name"], manifest["version"] = "other", "9.9.9"


def test_a_release_folder_holds_its_version(release, tmp_path):
    """In a folder named by a version the manifest must hold it; the parent's name and a
    copy under another (non-version) folder name are not held to the release's place."""
    placed = Path(shutil.copytree(release, tmp_path / "kept-as-v1" / release.name))
    assert check_release(placed).ok
    _edit_manifest(_rename)(placed)
    messages = [str(p) for p in check_release(placed).problems_of("manifest-identity")]
    assert messages == [f"manifest.json: version '9.9.9', but the release folder is {release.name}"]
    for name in ("my-copy", "1.0.0-backup"):  # copies' names, not versions it claims
        copied = Path(shutil.copytree(placed, tmp_path / name))
        assert not check_release(copied).problems_of("manifest-identity")


@pytest.mark.parametrize("column", ["yield", "experience_index"])
def test_a_sorted_order_is_recomputed_by_its_rule(release, tmp_path, column):
    """Manifest and config both say sorted by ``column`` (hashes recomputed): the order must
    be that sort. The fixture's yields are 0.5, 0.3, 0.7 in experience order (not sorted)."""
    root = Path(shutil.copytree(release, tmp_path / "release"))

    def claim(manifest: dict) -> None:
        rule = {"mode": "sorted", "column": column, "descending": False}
        manifest["pipeline_config"]["release"]["order"].update(rule)
        manifest["pipeline_config_sha256"] = sha256_json(manifest["pipeline_config"])
        manifest["order"] = {**rule, "seed": None}

    _edit_manifest(claim)(root)
    report = check_release(root)
    assert not report.problems_of("manifest-config")
    messages = [str(p) for p in report.problems_of("experience-order")]
    if column == "experience_index":
        assert messages == []
    else:
        assert messages == [
            "manifest.json: object mesh_boxes_flat_box: experience_order is not sorted by "
            "yield (manifest order): position 0 holds mesh_boxes_flat_box, the rule puts "
            "mesh_boxes_small_box there"
        ]


def test_an_objects_candidates_are_its_released_grasps_when_failures_are(
    release_with_failures, tmp_path
):
    root = Path(shutil.copytree(release_with_failures, tmp_path / "release"))
    _edit_object("n_candidates", lambda n: n + 1)(root)
    messages = [str(p) for p in check_release(root).problems_of("counts")]
    assert any(
        f"object {OBJECT}: n_candidates = " in m and "grasps released" in m for m in messages
    )


def test_there_are_at_least_fifteen_kinds():
    assert len(CASES) >= 15  # plus the visual-tactile kinds in tests/tactile


def test_the_reader_refuses_a_null_item_with_the_same_message(release, tmp_path):
    root = Path(shutil.copytree(release, tmp_path / "release"))
    _edit_grasps("joint_angles", _set_item(0, 2, None))(root)
    problem = check_release(root).problems_of("table-schemas")[0]
    with pytest.raises(ReleaseFormatError) as error:
        open_release(root)
    assert f"{PART}: object {OBJECT}, grasp {problem.grasp_id}" in str(error.value)
    assert "joint_angles has a null item" in str(error.value)


def test_the_stream_refuses_a_null_item_it_reads(release):
    from graspdata.release.nulls import NullItemError
    from graspdata.stream.columns import grasp_arrays

    table = pq.ParquetFile(release / PART).read_row_group(0)
    angles = table.column("joint_angles").to_pylist()
    angles[3][0] = None
    table = replace_column(table, "joint_angles", angles)
    with pytest.raises(NullItemError, match=r"grasp .*-\d{6}: joint_angles has a null item"):
        grasp_arrays(table, None, False, len(angles[0]))


def test_the_stream_names_the_right_grasp_in_a_table_of_several_chunks(release):
    from graspdata.release.nulls import NullItemError, check_null_items

    parquet = pq.ParquetFile(release / PART)
    clean, damaged = parquet.read_row_group(0), parquet.read_row_group(1)
    angles = damaged.column("joint_angles").to_pylist()
    angles[1][0] = None
    table = pa.concat_tables([clean, replace_column(damaged, "joint_angles", angles)])
    assert table.column("joint_angles").num_chunks == 2
    expected = damaged.column("grasp_id")[1].as_py()
    with pytest.raises(NullItemError, match=f"grasp {expected}: joint_angles has a null item"):
        check_null_items(table)


def test_checks_that_need_the_object_table_are_skipped_without_it(release, tmp_path):
    root = Path(shutil.copytree(release, tmp_path / "release"))
    (root / "objects.parquet").unlink()
    status = {c["name"]: c["status"] for c in check_release(root).to_json()["checks"]}
    assert status["split-rule"] == status["filter-rule"] == "skipped"  # not "passed"


def _label_audit(root: Path, n_trials: int) -> dict:
    """A label audit of ``n_trials`` trials as the simulate stage writes it (8 of 10 agree)."""
    timestep = json.loads((root / "trial_params.json").read_text())["params"]["timestep_s"]
    return {
        "n_trials": n_trials,
        "n_success_agree": 9,
        "n_label_agree": 8,
        "agreement_fraction": 0.8,
        "success_agreement_fraction": 0.9,
        "nominal_timestep_s": timestep,
        "audit_timestep_s": timestep / 2,
        "seed": 3,
        "hold": {
            "duration_s": 1.0,
            "n_grasps": 5,
            "n_held_palm_down": 5,
            "n_held_palm_up": 4,
            "held_fraction_palm_down": 1.0,
            "held_fraction_palm_up": 0.8,
        },
    }


def test_the_label_audit_agrees_with_itself_and_the_release(release, tmp_path):
    """A label audit's fractions are its counts' ratios and its sample lies within the
    release's trials: 8 of 10 agreeing at 0.8 passes; 8 of 5000 still claiming 0.8 fails,
    naming both figures."""
    root = Path(shutil.copytree(release, tmp_path / "release"))
    _edit_manifest(lambda m: m["simulation"].update(label_audit=_label_audit(root, 10)))(root)
    assert check_release(root).status("label-audit") == "passed"
    _edit_manifest(lambda m: m["simulation"].update(label_audit=_label_audit(root, 5000)))(root)
    messages = [str(p) for p in check_release(root).problems_of("label-audit")]
    assert any("agreement_fraction 0.8, but 8/5000 n_trials" in m for m in messages), messages
    assert any("n_trials 5000, but the objects had" in m for m in messages), messages
    broken = _label_audit(root, 10)
    broken["hold"]["n_held_palm_up"] = 7
    broken["audit_timestep_s"] = broken["nominal_timestep_s"]
    _edit_manifest(lambda m: m["simulation"].update(label_audit=broken))(root)
    messages = [str(p) for p in check_release(root).problems_of("label-audit")]
    assert any("hold.n_held_palm_up 7 > hold.n_grasps 5" in m for m in messages), messages
    assert any("is not half nominal_timestep_s" in m for m in messages), messages


def test_the_label_audit_samples_exactly_its_rule_s_number_of_trials(release, tmp_path):
    """With simulate.audit_trials recorded, the audit re-ran min(audit_trials, trials) trials
    and held min(audit_trials, successes), over every object not rejected (dropped objects'
    trials and unreleased failures included: objects.parquet counts them)."""
    root = Path(shutil.copytree(release, tmp_path / "release"))
    objects = pq.read_table(root / "objects.parquet").to_pylist()
    trials = sum(r["n_candidates"] for r in objects)
    successes = sum(r["n_success"] for r in objects)
    assert (trials, successes) == (110, sum(load_manifest(root)["counts"]["grasps"].values()))

    def messages() -> list[str]:
        return [str(p) for p in check_release(root).problems_of("label-audit")]

    for audit_trials, n_trials, n_grasps in ((10, 10, 10), (1000, trials, successes)):
        _edit_manifest(_audited(audit_trials, n_trials, n_grasps))(root)
        assert messages() == [], (audit_trials, messages())
    _edit_manifest(_audited(10, 9, 10))(root)
    assert messages() == [
        "manifest.json: simulation.label_audit: n_trials 9, but the audit samples "
        "min(pipeline_config.simulate.audit_trials 10, the 110 trials of the objects not "
        "rejected (n_candidates)) = 10"
    ]
    _edit_manifest(_audited(1000, trials, successes - 1))(root)
    assert messages() == [
        f"manifest.json: simulation.label_audit: hold.n_grasps {successes - 1}, but the audit "
        f"samples min(pipeline_config.simulate.audit_trials 1000, the {successes} successes of "
        f"the objects not rejected (n_success)) = {successes}"
    ]
    # a rejected object's trials are not audited (audited_object_ids)
    _edit_object("status", "rejected", "mesh_round_ball")(root)
    _edit_manifest(_audited(1000, trials, successes))(root)
    assert any("the 98 trials of the objects not rejected" in m for m in messages())
    _edit_manifest(_audited(1000, 98, successes))(root)
    assert messages() == []


def test_an_unreadable_file_does_not_stop_the_checksum_check_of_the_others(release, tmp_path):
    root = Path(shutil.copytree(release, tmp_path / "release"))
    (root / "objects.parquet").write_bytes(b"not parquet")
    _cloud_without_crc32c(root)  # a later file the check must still reach
    report = check_release(root)
    messages = [str(p) for p in report.problems_of("checksums")]
    assert messages and all("crc32c" in m for m in messages), messages  # no "cannot be checked"
    assert report.problems_of("table-schemas")  # the unreadable table, named where it belongs


def test_the_failure_reasons_sum_to_the_kept_objects_failed_trials(release, release_with_failures):
    """The card's failure table counts every trial of the kept objects, released or not."""
    for root in (release, release_with_failures):
        objects = pq.read_table(root / "objects.parquet").to_pylist()
        failed = sum(r["n_candidates"] - r["n_success"] for r in objects if r["kept"])
        card = (root / "data_card.md").read_text()
        table = card[card.index("| reason | trials |") :].split("\n\n")[0].splitlines()[2:]
        assert sum(int(row.split("|")[2]) for row in table) == failed > 0
        assert check_release(root).status("card-figures") == "passed"


def test_a_family_named_like_a_split_is_not_a_split_row(release, tmp_path):
    """A mesh folder's family is its top folder (``meshes/test/...``), so a row of the card's
    family table can start as a split table row does: only the split table's rows count."""
    root = Path(shutil.copytree(release, tmp_path / release.name))
    family_row = r"^(\| )([^|\s]+)( \| \d+ \| \d+ \| \d+ \| \d+ \| [0-9.]+ \|)$"
    _edit_card(family_row, lambda m: f"{m[1]}test{m[3]}")(root)
    card = (root / "data_card.md").read_text()
    assert len(re.findall(r"^\| test \|", card, re.M)) == 2  # the split's row and the family's
    report = check_release(root)
    assert report.ok, report.lines()


def test_a_label_audit_without_its_hold_test_fails_since_format_3_1(release, tmp_path):
    """Since 3.1.0 the simulate stage writes the hold test with every label audit, so one
    without it (deleted by a script) fails."""
    root = Path(shutil.copytree(release, tmp_path / "release"))

    def without_hold(manifest: dict) -> None:
        _audited(10, 10, 10)(manifest)
        del manifest["simulation"]["label_audit"]["hold"]

    _edit_manifest(without_hold)(root)
    messages = [str(p) for p in check_release(root).problems_of("label-audit")]
    assert messages == [
        "manifest.json: simulation.label_audit: no hold audit: the simulate stage writes one "
        "with every label audit since format 3.1.0"
    ]
