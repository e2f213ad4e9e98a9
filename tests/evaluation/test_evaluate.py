"""``graspdata evaluate``: generated grasps through the simulate protocol, judged by the physics."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import graspdata
from graspdata.cli.main import app
from graspdata.evaluation.predictions import PredictionsError, read_predictions
from graspdata.hands.spec import load_hand_spec
from graspdata.release.reader import open_release
from graspdata.sim import object_trials
from graspdata.sim.object_trials import ObjectTrials
from graspdata.trial_params import read_sim_params
from tests.evaluation.conftest import SUCCESS_COLUMNS


def _write(table: pa.Table, path):
    pq.write_table(table, path)
    return path


def _with_column(table: pa.Table, name: str, values: list) -> pa.Table:
    index = table.column_names.index(name)
    return table.set_column(index, name, pa.array(values, pa.list_(pa.float64())))


def test_the_releases_own_successes_succeed_again(release, successes, tmp_path):
    """The settled grasps the sampler found, given back as predictions, mostly hold.

    They are not all re-found: the derived pre-grasp (4 cm back, flexion opened) is not the
    sampled one, so closing starts elsewhere and may settle on another grasp.
    """
    predictions = _write(successes.select(SUCCESS_COLUMNS), tmp_path / "own.parquet")
    report = graspdata.evaluate(predictions, release, tmp_path / "out", workers=2)
    rate = report.success_rate("own")
    assert rate >= 0.6, rate
    outcomes = pq.read_table(report.outcomes_path)
    assert outcomes.num_rows == successes.num_rows
    assert pc.all(outcomes.column("valid")).as_py()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())["methods"]["own"]
    assert summary["n_success"] == round(rate * successes.num_rows)
    assert summary["penetration_depth_cm"] is not None and summary["penetration_depth_cm"] >= 0
    assert summary["generated_penetration_depth_cm"] >= 0
    assert 0 < summary["diversity"]["joint_entropy_nats_mean"] <= math.log(100)
    assert "| own |" in (tmp_path / "out" / "report.md").read_text()


def test_an_open_hand_at_the_same_poses_holds_nothing(release, successes, tmp_path):
    hand = load_hand_spec(open_release(release).hand_dir)
    lower = hand.joint_limits_rad[0].tolist()
    open_hand = _with_column(
        successes.select(SUCCESS_COLUMNS), "joint_angles", [lower] * successes.num_rows
    )
    report = graspdata.evaluate(
        _write(open_hand, tmp_path / "open.parquet"), release, tmp_path / "out", workers=2
    )
    assert report.success_rate("open") <= 0.05


def test_wrist_noise_lowers_the_success_rate(release, successes, tmp_path):
    rng = np.random.default_rng(0)
    base = successes.select(SUCCESS_COLUMNS)
    files = []
    for noise_m in (0.0, 0.05):
        moved = np.stack(base.column("wrist_translation").to_numpy(zero_copy_only=False))
        moved = moved + rng.normal(0.0, noise_m, moved.shape)
        table = _with_column(base, "wrist_translation", moved.tolist())
        files.append(_write(table, tmp_path / f"noise_{int(noise_m * 1000)}mm.parquet"))
    report = graspdata.evaluate(files, release, tmp_path / "out", workers=2)
    exact, noisy = report.success_rate("noise_0mm"), report.success_rate("noise_50mm")
    assert noisy < exact - 0.2, (exact, noisy)


def test_bad_rows_are_named_and_the_others_run(release, successes, tmp_path):
    hand = load_hand_spec(open_release(release).hand_dir)
    lower, upper = hand.joint_limits_rad
    good = successes.slice(0, 1).select(SUCCESS_COLUMNS).to_pylist()[0]
    rows = {
        "unknown object": {**good, "object_id": "no_such_object"},
        "short theta": {**good, "joint_angles": good["joint_angles"][:5]},
        "nan": {**good, "wrist_translation": [float("nan"), 0.0, 0.0]},
        "beyond float32": {**good, "wrist_translation": [1e39, 0.0, 0.0]},  # Inf as float32
        "absurdly far": {**good, "wrist_translation": [1e30, 0.0, 0.0]},  # finite as float32
        "50 m away": {
            **good,
            "wrist_translation": [float(v) + 50.0 for v in good["wrist_translation"]],
        },
        "bad quaternion": {**good, "wrist_quaternion_wxyz": [0.5, 0.0, 0.0, 0.0]},
        "far outside": {**good, "joint_angles": [float(v) - 0.1 for v in lower]},
        "near quaternion": {
            **good,
            "wrist_quaternion_wxyz": [v * 1.0005 for v in good["wrist_quaternion_wxyz"]],
        },
        "just outside": {**good, "joint_angles": [float(v) + 0.005 for v in upper]},
    }
    table = pa.Table.from_pylist(
        [{**row, "label": label} for label, row in rows.items()],
        schema=pa.schema(
            [
                ("object_id", pa.string()),
                ("wrist_translation", pa.list_(pa.float64())),
                ("wrist_quaternion_wxyz", pa.list_(pa.float64())),
                ("joint_angles", pa.list_(pa.float64())),
                ("label", pa.string()),
            ]
        ),
    )
    report = graspdata.evaluate(_write(table, tmp_path / "bad.parquet"), release, tmp_path / "o")
    outcomes = {r["label"]: r for r in pq.read_table(report.outcomes_path).to_pylist()}
    expected = {
        "unknown object": "unknown object 'no_such_object'",
        "short theta": "joint_angles: 5 values, expected 20",
        "nan": "wrist_translation: NaN or Inf",
        "beyond float32": "wrist_translation: beyond float32's range",
        "absurdly far": "wrist_translation: 1e+30 m from the object's origin, farther than",
        "50 m away": "m within which the hand can touch it (object radius",
        "bad quaternion": "wrist_quaternion_wxyz: norm 0.5, not within 1e-3 of 1",
        "far outside": "outside the hand's limits",
    }
    for label, reason in expected.items():
        row = outcomes[label]
        assert (row["valid"], row["failure_reason"]) == (False, "invalid_grasp"), label
        assert reason in row["invalid_reason"], (label, row["invalid_reason"])
    for label in ("near quaternion", "just outside"):  # normalised / clipped, then simulated
        assert outcomes[label]["valid"] and outcomes[label]["sim_steps"] > 0, label
        assert outcomes[label]["failure_reason"] != "invalid_grasp"


def test_a_file_without_the_required_columns_is_one_clear_error(release, tmp_path):
    path = _write(pa.table({"object_id": ["a"], "pose": [[0.0]]}), tmp_path / "p.parquet")
    with pytest.raises(PredictionsError, match=r"missing required columns \['wrist_translation'"):
        graspdata.evaluate(path, release, tmp_path / "out")


def test_a_rerun_simulates_nothing(release, successes, tmp_path, monkeypatch):
    predictions = _write(successes.slice(0, 6).select(SUCCESS_COLUMNS), tmp_path / "p.parquet")
    first = graspdata.evaluate(predictions, release, tmp_path / "out", workers=1)
    monkeypatch.setattr(object_trials, "run_trial", lambda *a: pytest.fail("simulated again"))
    again = graspdata.evaluate(predictions, release, tmp_path / "out", workers=1)
    assert all(task.cache_hit for task in again.tasks)
    assert again.summary["methods"] == first.summary["methods"]


def test_npz_and_h5_predictions_give_the_parquet_outcomes(release, successes, tmp_path):
    table = successes.slice(0, 5).select(SUCCESS_COLUMNS)
    columns = {name: table.column(name).to_pylist() for name in SUCCESS_COLUMNS}
    arrays = {k: np.asarray(v) if k != "object_id" else np.asarray(v) for k, v in columns.items()}
    np.savez(tmp_path / "p.npz", **arrays)
    with h5py.File(tmp_path / "p.h5", "w") as file:
        for name, values in arrays.items():
            file[name] = values.astype("S") if name == "object_id" else values
    _write(table, tmp_path / "p.parquet")
    report = graspdata.evaluate(
        [tmp_path / "p.parquet", tmp_path / "p.npz", tmp_path / "p.h5"],
        release,
        tmp_path / "out",
        methods=["parquet", "npz", "h5"],
    )
    outcomes = pq.read_table(report.outcomes_path).to_pylist()
    by_method = {
        m: [(r["success"], r["settled_joint_angles"]) for r in outcomes if r["method"] == m]
        for m in ("parquet", "npz", "h5")
    }
    assert by_method["parquet"] == by_method["npz"] == by_method["h5"]


def test_every_outcome_carries_what_re_simulates_it(release, successes, tmp_path):
    """The recorded pre-grasp, target and seed, through the simulate stage's own code again."""
    predictions = _write(successes.slice(0, 4).select(SUCCESS_COLUMNS), tmp_path / "p.parquet")
    report = graspdata.evaluate(predictions, release, tmp_path / "out")
    opened = open_release(release)
    hand = load_hand_spec(opened.hand_dir)
    params = read_sim_params(opened.trial_params_path.parent)
    for row in pq.read_table(report.outcomes_path).to_pylist():
        trials = ObjectTrials(hand, opened.object_dir(row["object_id"]), params)
        result = trials.run(row)  # pregrasp_*, target_joint_angles and seed are its columns
        assert result.success == row["success"]
        settled = np.asarray(result.settled_theta_rad, np.float32).tolist()
        assert settled == row["settled_joint_angles"]


def test_extra_columns_are_kept_and_clashes_renamed(release, successes, tmp_path):
    table = successes.slice(0, 3).select([*SUCCESS_COLUMNS, "grasp_id"])
    table = table.append_column("success", pa.array([True] * 3))
    report = graspdata.evaluate(_write(table, tmp_path / "p.parquet"), release, tmp_path / "o")
    outcomes = pq.read_table(report.outcomes_path)
    assert outcomes.column("grasp_id").to_pylist() == table.column("grasp_id").to_pylist()
    assert outcomes.column("input_success").to_pylist() == [True] * 3
    assert (
        outcomes.column("wrist_translation").to_pylist()
        == pc.cast(table.column("wrist_translation"), pa.list_(pa.float64())).to_pylist()
    )


def test_a_workdir_is_a_source_too(judged_run, successes, tmp_path):
    workdir, release = judged_run
    predictions = _write(successes.slice(0, 4).select(SUCCESS_COLUMNS), tmp_path / "p.parquet")
    from_release = graspdata.evaluate(predictions, release, tmp_path / "a")
    from_workdir = graspdata.evaluate(predictions, workdir, tmp_path / "b")
    assert from_workdir.summary["protocol"]["source_kind"] == "workdir"
    manifest = open_release(release).manifest
    assert from_release.summary["protocol"]["source"] == (
        f"release {manifest.name} {manifest.version}"
    )
    assert from_workdir.summary["protocol"]["source"] == f"workdir {workdir.name}"
    for report in (from_release, from_workdir):  # the same summary wherever it ran
        assert str(tmp_path) not in (report.out_dir / "summary.json").read_text()
    assert (
        from_workdir.summary["protocol"]["params_sha256"]
        == (from_release.summary["protocol"]["params_sha256"])
    )
    rows = [pq.read_table(r.outcomes_path).select(["success", "settled_joint_angles"]).to_pylist()
            for r in (from_release, from_workdir)]  # fmt: skip
    assert rows[0] == rows[1]


def _compare(ours, baseline, release, out):
    """``graspdata evaluate OURS --compare BASELINE``, which must succeed."""
    result = CliRunner().invoke(
        app,
        ["--quiet", "evaluate", str(ours), "--compare", str(baseline), "--objects", str(release),
         "--out", str(out), "-j", "1"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    return result


def test_the_command_compares_methods_in_one_table(release, successes, tmp_path):
    a = _write(successes.slice(0, 3).select(SUCCESS_COLUMNS), tmp_path / "a.parquet")
    b = _write(successes.slice(3, 3).select(SUCCESS_COLUMNS), tmp_path / "b.parquet")
    result = _compare(a, b, release, tmp_path / "out")
    assert "| a |" in result.output and "| b |" in result.output
    missing = CliRunner().invoke(
        app,
        ["evaluate", str(tmp_path / "none.parquet"), "--objects", str(release),
         "--out", str(tmp_path / "never")],
    )  # fmt: skip
    assert missing.exit_code == 2 and "no such file" in missing.output
    assert not (tmp_path / "never").exists()


def test_one_grasp_gets_one_trial_whatever_the_method_name_or_row_order(
    release, successes, tmp_path
):
    grasps = successes.slice(0, 4).select(SUCCESS_COLUMNS)
    ours = _write(grasps, tmp_path / "ours.parquet")
    baseline = _write(grasps.take([3, 2, 1, 0]), tmp_path / "baseline.parquet")
    _compare(ours, baseline, release, tmp_path / "out")
    outcomes = pq.read_table(tmp_path / "out" / "outcomes.parquet").to_pylist()
    by_method: dict[str, dict] = {}
    for row in outcomes:  # common random numbers: the same shake for the same grasp
        key = (row["object_id"], tuple(row["wrist_translation"]))
        by_method.setdefault(row["method"], {})[key] = (row["seed"], row["success"])
    assert by_method["ours"] == by_method["baseline"] and len(by_method["ours"]) == 4


def test_random_poses_near_the_object_rarely_hold(release, successes, tmp_path):
    hand = load_hand_spec(open_release(release).hand_dir)
    rng = np.random.default_rng(1)
    n = 24
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    lower, upper = hand.joint_limits_rad
    table = pa.table(
        {
            "object_id": successes.column("object_id").to_pylist()[:n],
            "wrist_translation": (directions * rng.uniform(0.02, 0.12, (n, 1))).tolist(),
            "wrist_quaternion_wxyz": quats.tolist(),
            "joint_angles": rng.uniform(lower, upper, (n, len(lower))).tolist(),
        }
    )
    report = graspdata.evaluate(_write(table, tmp_path / "random.parquet"), release, tmp_path / "o")
    assert report.success_rate("random") <= 0.1


def test_awkward_tables_still_evaluate(release, successes, tmp_path):
    """Internal-looking names, a clash with an already-renamed column, mixed extra types."""
    base = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    first = (
        base.append_column("_row", pa.array([7, 8]))
        .append_column("success", pa.array([True, False]))
        .append_column("input_success", pa.array([1, 2]))
        .append_column("score", pa.array([0.5, 0.25], pa.float32()))
    )
    second = base.append_column("score", pa.array([1.5, 2.5], pa.float64()))
    report = graspdata.evaluate(
        [_write(first, tmp_path / "a.parquet"), _write(second, tmp_path / "b.parquet")],
        release,
        tmp_path / "out",
        methods=["same", "same"],
    )
    outcomes = pq.read_table(report.outcomes_path)
    assert outcomes.column("_row").to_pylist() == [7, 8, None, None]
    assert outcomes.column("input_success").to_pylist() == [True, False, None, None]
    assert outcomes.column("input_input_success").to_pylist() == [1, 2, None, None]
    # one method over two files: indices continue, so no two grasps share an identity
    indices = outcomes.column("grasp_index").to_pylist()
    keys = list(zip(outcomes.column("object_id").to_pylist(), indices, strict=True))
    assert len(set(keys)) == 4 and all(outcomes.column("valid").to_pylist())


def test_given_grasp_indices_are_checked(release, successes, tmp_path):
    table = successes.slice(0, 4).select(SUCCESS_COLUMNS)
    same_object = [table.column("object_id")[0].as_py()] * 4
    table = table.set_column(0, "object_id", pa.array(same_object))
    table = table.append_column("grasp_index", pa.array([3, None, -1, 3], pa.int64()))
    report = graspdata.evaluate(_write(table, tmp_path / "p.parquet"), release, tmp_path / "o")
    rows = pq.read_table(report.outcomes_path).to_pylist()
    assert rows[0]["valid"]
    assert "grasp_index None" in rows[1]["invalid_reason"]
    assert "grasp_index -1" in rows[2]["invalid_reason"]
    assert rows[3]["invalid_reason"] == "duplicate grasp_index 3 (first at row 0)"


def test_the_cache_does_not_depend_on_row_positions(release, successes, tmp_path, monkeypatch):
    table = successes.slice(0, 3).select(SUCCESS_COLUMNS)
    first = graspdata.evaluate(table, release, tmp_path / "out", workers=1)
    assert first.methods == ["predictions"]  # a table's method is not its content hash
    columns = ["success", "settled_joint_angles"]
    before = pq.read_table(first.outcomes_path).select(columns).to_pylist()
    bad = pa.table(
        {
            "object_id": ["unknown"],
            "wrist_translation": [[0.0, 0.0, 0.0]],
            "wrist_quaternion_wxyz": [[1.0, 0.0, 0.0, 0.0]],
            "joint_angles": [[0.0]],
        }
    ).cast(table.schema)
    monkeypatch.setattr(object_trials, "run_trial", lambda *a: pytest.fail("simulated again"))
    again = graspdata.evaluate(pa.concat_tables([bad, table]), release, tmp_path / "out")
    assert all(task.cache_hit for task in again.tasks)
    rows = pq.read_table(again.outcomes_path).to_pylist()
    assert [r["row"] for r in rows] == [0, 1, 2, 3] and not rows[0]["valid"]
    assert pq.read_table(again.outcomes_path).slice(1).select(columns).to_pylist() == before


def test_unreadable_or_empty_predictions_are_one_clear_error(release, successes, tmp_path):
    corrupt = tmp_path / "corrupt.parquet"
    corrupt.write_bytes(b"PAR1 not really")
    with pytest.raises(PredictionsError, match="corrupt.parquet: cannot be read"):
        graspdata.evaluate(corrupt, release, tmp_path / "a")
    empty = _write(successes.slice(0, 0).select(SUCCESS_COLUMNS), tmp_path / "empty.parquet")
    with pytest.raises(PredictionsError, match="no rows"):
        graspdata.evaluate(empty, release, tmp_path / "b")


def test_files_of_one_name_are_not_merged_into_one_method(release, successes, tmp_path):
    table = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = _write(table, tmp_path / "a" / "preds.parquet")
    second = _write(table, tmp_path / "b" / "preds.parquet")
    with pytest.raises(PredictionsError, match="would all be called 'preds'; name each"):
        graspdata.evaluate([first, second], release, tmp_path / "o")
    named = graspdata.evaluate([first, second], release, tmp_path / "o", methods=["a", "b"])
    assert named.methods == ["a", "b"]


def test_a_given_method_name_wins_over_the_method_column(release, successes, tmp_path):
    table = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    table = table.append_column("method", pa.array(["cvae"] * 2))
    path = _write(table, tmp_path / "p.parquet")
    assert graspdata.evaluate(path, release, tmp_path / "o").methods == ["cvae"]
    assert graspdata.evaluate(path, release, tmp_path / "n", methods=["mine"]).methods == ["mine"]
    as_table = graspdata.evaluate(table, release, tmp_path / "t")  # a table keeps its column
    assert as_table.methods == ["cvae"]


def test_a_folder_whose_parts_disagree_on_grasp_index_is_one_clear_error(
    release, successes, tmp_path
):
    table = successes.slice(0, 4).select(SUCCESS_COLUMNS)
    folder = tmp_path / "parts"
    folder.mkdir()
    _write(table.slice(0, 2).append_column("grasp_index", pa.array([0, 1])), folder / "0.parquet")
    _write(table.slice(2, 2), folder / "1.parquet")
    with pytest.raises(PredictionsError, match="1.parquet has no grasp_index column but other"):
        graspdata.evaluate(folder, release, tmp_path / "o")


def test_files_of_one_name_with_method_columns_name_their_own_rows(release, successes, tmp_path):
    table = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    paths = []
    for method in ("cvae", "diffusion"):
        (tmp_path / method).mkdir()
        with_method = table.append_column("method", pa.array([method] * 2))
        paths.append(_write(with_method, tmp_path / method / "preds.parquet"))
    report = graspdata.evaluate(paths, release, tmp_path / "o")
    assert report.methods == ["cvae", "diffusion"]


def test_a_failed_task_is_reported_by_the_runner_not_a_traceback(
    release, successes, tmp_path, monkeypatch
):
    predictions = _write(successes.slice(0, 4).select(SUCCESS_COLUMNS), tmp_path / "p.parquet")
    out = tmp_path / "out"
    args = ["evaluate", str(predictions), "--objects", str(release), "--out", str(out), "-j", "1"]
    assert CliRunner().invoke(app, args).exit_code == 0
    assert (out / "summary.json").is_file()

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(object_trials, "run_trial", crash)
    (out / "shards").rename(tmp_path / "moved")  # the cached outcomes: simulate again
    failed = CliRunner().invoke(app, args)
    assert failed.exit_code == 1, failed.output
    assert failed.exception is None or isinstance(failed.exception, SystemExit)
    assert "incomplete: evaluate" in failed.output and "disk full" in failed.output
    reports = (".json", ".md", ".png")
    left = sorted(
        p.name for p in out.rglob("*") if p.suffix in reports and p.name != "pipeline.resolved.json"
    )
    assert left == [], left  # no report of part of the grasps, nor the old one
    with pytest.raises(RuntimeError, match="evaluation tasks failed"):  # the Python API raises
        graspdata.evaluate(predictions, release, out, workers=1)


def test_status_of_an_evaluation_folder_shows_the_evaluation(release, successes, tmp_path):
    """`graspdata evaluate --out EV` records its config, so `graspdata status EV` shows the
    evaluate stage; a pipeline workdir used as --out keeps its own recorded config."""
    from graspdata.runs.status import workdir_status

    predictions = _write(successes.slice(0, 3).select(SUCCESS_COLUMNS), tmp_path / "p.parquet")
    out = tmp_path / "ev"
    args = ["evaluate", str(predictions), "--objects", str(release), "--out", str(out), "-j", "1"]
    assert CliRunner().invoke(app, args).exit_code == 0
    assert [(s.stage, s.state) for s in workdir_status(out)] == [("evaluate", "done")]
    assert CliRunner().invoke(app, args).exit_code == 0  # again: still an evaluation folder
    assert [s.stage for s in workdir_status(out)] == ["evaluate"]
    work = tmp_path / "work"
    work.mkdir()
    recorded = '{"pipeline": {"name": "mine", "stages": ["objects"]}, "objects": {"sets": []}}'
    (work / "pipeline.resolved.json").write_text(recorded)
    args[args.index(str(out))] = str(work)
    assert CliRunner().invoke(app, args).exit_code == 0
    assert (work / "pipeline.resolved.json").read_text() == recorded


def test_an_output_folder_inside_the_predictions_folder_is_refused(release, successes, tmp_path):
    """Its outcomes and shards would be read back as predictions by the next run."""
    table = successes.slice(0, 3).select(SUCCESS_COLUMNS)
    folder = tmp_path / "preds"
    folder.mkdir()
    _write(table, folder / "part-0.parquet")
    with pytest.raises(PredictionsError, match="inside the predictions folder"):
        graspdata.evaluate(folder, release, folder / "eval")
    old = folder / "old_eval"  # an evaluation folder left there: not read as predictions
    old.mkdir()
    (old / "pipeline.resolved.json").write_text("{}")
    _write(table, old / "outcomes.parquet")
    (old / "shards").mkdir()
    _write(table, old / "shards" / "x.parquet")
    assert read_predictions(folder).num_rows == 3


def test_a_folder_part_without_a_required_column_is_one_clear_error(successes, tmp_path):
    table = successes.slice(0, 4).select(SUCCESS_COLUMNS)
    folder = tmp_path / "parts"
    folder.mkdir()
    _write(table.slice(0, 2), folder / "a.parquet")
    _write(table.slice(2, 2).drop_columns(["joint_angles"]), folder / "b.parquet")
    with pytest.raises(PredictionsError, match=r"b.parquet: missing required columns \['joint_an"):
        read_predictions(folder)


def test_a_new_run_that_stops_leaves_no_old_results(release, successes, tmp_path, monkeypatch):
    """Old outcomes beside a new run's recorded config would be taken for its results."""
    from graspdata.evaluation import stage

    out = tmp_path / "out"
    first = _write(successes.slice(0, 2).select(SUCCESS_COLUMNS), tmp_path / "a.parquet")
    graspdata.evaluate(first, release, out, workers=1)
    results = ("outcomes.parquet", "summary.json", "report.md")
    assert all((out / name).is_file() for name in results)

    class Stopped(Exception):
        pass

    def stop(*args, **kwargs):
        raise Stopped  # as a SIGTERM between planning and the trials

    monkeypatch.setattr(stage, "run_planned", stop)
    with pytest.raises(Stopped):  # the same inputs again: their results stay
        graspdata.evaluate(first, release, out, workers=1)
    assert all((out / name).is_file() for name in results)
    other = _write(successes.slice(2, 2).select(SUCCESS_COLUMNS), tmp_path / "b.parquet")
    with pytest.raises(Stopped):
        graspdata.evaluate(other, release, out, workers=1)
    assert [name for name in results if (out / name).exists()] == []


def test_rejected_input_leaves_no_output_folder(release, successes, tmp_path):
    empty = successes.slice(0, 0).select(SUCCESS_COLUMNS)
    with pytest.raises(PredictionsError, match="no rows"):
        graspdata.evaluate(empty, release, tmp_path / "api")
    assert not (tmp_path / "api").exists()
    path = _write(empty, tmp_path / "empty.parquet")
    args = ["evaluate", str(path), "--objects", str(release), "--out", str(tmp_path / "cli")]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "no rows" in result.output, result.output
    assert not (tmp_path / "cli").exists()


def test_predictions_for_another_hand_are_one_error_naming_the_hand(release, successes, tmp_path):
    hand = load_hand_spec(open_release(release).hand_dir)
    table = successes.slice(0, 3).select(SUCCESS_COLUMNS)
    longer = [list(v) + [0.0, 0.0] for v in table.column("joint_angles").to_pylist()]
    path = _write(_with_column(table, "joint_angles", longer), tmp_path / "p.parquet")
    n = len(hand.joint_names)
    with pytest.raises(
        PredictionsError, match=rf"{n + 2} values, but the hand {hand.name} has {n}"
    ):
        graspdata.evaluate(path, release, tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_a_float_grasp_index_of_whole_numbers_is_accepted(release, successes, tmp_path):
    """As pandas writes an integer column with a missing value."""
    table = successes.slice(0, 3).select(SUCCESS_COLUMNS)
    table = table.append_column("grasp_index", pa.array([4.0, 2.5, None], pa.float64()))
    report = graspdata.evaluate(_write(table, tmp_path / "p.parquet"), release, tmp_path / "o")
    rows = pq.read_table(report.outcomes_path).to_pylist()
    assert rows[0]["valid"] and rows[0]["grasp_index"] == 4
    assert "grasp_index 2.5 is not" in rows[1]["invalid_reason"]
    assert "grasp_index None is not" in rows[2]["invalid_reason"]


def test_an_empty_method_name_is_refused(release, successes, tmp_path):
    """The outcomes schema wants a name, and the report a row label."""
    from graspdata.config import ConfigError

    table = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    path = _write(table.append_column("method", pa.array(["", "cvae"])), tmp_path / "p.parquet")
    with pytest.raises(PredictionsError, match="row 0 has an empty method name"):
        graspdata.evaluate(path, release, tmp_path / "o")
    with pytest.raises(ConfigError, match="methods"):
        graspdata.evaluate(table, release, tmp_path / "o", methods=[""])


def test_npz_files_that_are_not_one_row_per_grasp_are_named_clearly(tmp_path):
    rows = {
        "wrist_translation": np.zeros((2, 3)),
        "wrist_quaternion_wxyz": np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)),
        "joint_angles": np.zeros((2, 20)),
    }
    np.savez(tmp_path / "scalar.npz", object_id=np.asarray("mesh_box"), **rows)
    with pytest.raises(PredictionsError, match=r"object_id is a single value \(shape \(\)\)"):
        read_predictions(tmp_path / "scalar.npz")
    np.savez(tmp_path / "short.npz", object_id=np.asarray(["a", "b", "c"]), **rows)
    with pytest.raises(PredictionsError, match="different lengths .rows.: object_id 3, wrist_t"):
        read_predictions(tmp_path / "short.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip archive")
    with pytest.raises(PredictionsError, match=r"junk.npz: not a .npz file \(a zip archive"):
        read_predictions(tmp_path / "junk.npz")


def test_diversity_without_a_success_is_undefined_not_zero(release, successes, tmp_path):
    """0 nats would say every success has the same θ."""
    table = successes.slice(0, 2).select(SUCCESS_COLUMNS)
    table = table.set_column(0, "object_id", pa.array(["no_such_object"] * 2))
    report = graspdata.evaluate(table, release, tmp_path / "o")
    diversity = report.summary["methods"]["predictions"]["diversity"]
    assert diversity["joint_entropy_nats_mean"] is None
    assert diversity["joint_entropy_nats"] is None
    text = (tmp_path / "o" / "report.md").read_text()
    assert "mean joint-angle entropy – (no successful grasp)" in text


def test_a_generated_pose_inside_the_object_shows_in_the_generated_depth(
    release, successes, tmp_path
):
    """The trial's approach stops at first contact, so only the pose as given shows it."""
    from graspdata.rotations import rotate

    hand = load_hand_spec(open_release(release).hand_dir)
    base = successes.slice(0, 4).select(SUCCESS_COLUMNS)
    quats = base.column("wrist_quaternion_wxyz").to_pylist()
    moved = [
        (np.asarray(t) + 0.03 * rotate(np.asarray(q), np.asarray(hand.approach_axis))).tolist()
        for t, q in zip(base.column("wrist_translation").to_pylist(), quats, strict=True)
    ]
    deep = _with_column(base, "wrist_translation", moved)
    report = graspdata.evaluate([base, deep], release, tmp_path / "o", methods=["as", "deep"])
    generated = {
        m: report.summary["methods"][m]["generated_penetration_depth_cm"] for m in ("as", "deep")
    }
    assert generated["deep"] > generated["as"] + 0.5, generated  # 3 cm into it: well inside
    rows = pq.read_table(report.outcomes_path).to_pylist()
    assert all(r["generated_penetration_depth_m"] is not None for r in rows)
    assert "generated depth (cm)" in (tmp_path / "o" / "report.md").read_text()
