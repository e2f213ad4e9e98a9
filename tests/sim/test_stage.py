"""The simulation stage on real object folders: schema-valid records that replay exactly."""

from __future__ import annotations

import json
import shutil

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.config import (
    ObjectSetConfig,
    ObjectsStageConfig,
    ProcessingConfig,
    SampleStageConfig,
    SimulateStageConfig,
)
from graspdata.objects.stage import build_objects
from graspdata.release.replay import find_in_workdir, replay
from graspdata.sampling.stage import build_candidates
from graspdata.schemas import table_problems
from graspdata.sim import object_trials
from graspdata.sim.stage import build_trials
from graspdata.trial_params import read_sim_params
from graspdata.workdir import trials_dir
from tests.conftest import can_mesh, write_mesh


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    root = tmp_path_factory.mktemp("simulate")
    write_mesh(root / "meshes" / "can.stl", can_mesh(0.03, 0.11))
    processing = ProcessingConfig.model_validate({"point_count": 256})
    config = ObjectsStageConfig(
        sets=[ObjectSetConfig(source="mesh-dir", path=root / "meshes", mass_kg=0.15)],
        processing=processing,
    )
    work = root / "work"
    build_objects(work, config)
    build_candidates(work, SampleStageConfig(candidates_per_object=24), seed=0)
    build_trials(work, SimulateStageConfig().sim_params(), "dlr_hit_2")
    return work


def _rows(workdir):
    return pq.read_table(trials_dir(workdir) / "mesh_can.parquet").to_pylist()


def test_records_obey_the_schema_and_carry_what_replay_needs(workdir):
    table = pq.read_table(trials_dir(workdir) / "mesh_can.parquet")
    assert table.num_rows == 24
    assert table_problems(table.replace_schema_metadata(None), "trials", max_rows=24) == []
    params = read_sim_params(trials_dir(workdir))
    for row in table.to_pylist():
        assert row["params_sha256"] == params.params_hash()
        if row["success"]:
            assert row["failure_reason"] is None
            assert row["n_contacts"] > 0 and row["penetration_depth_m"] is not None
            assert row["object_drift_shake_m"] is not None
        else:
            assert row["failure_reason"] in {
                "pregrasp_collision",
                "no_contact",
                "dropped_under_gravity",
                "dropped_while_shaking",
                "sim_unstable",
            }


def test_a_light_can_gets_some_successes_and_some_failures(workdir):
    outcomes = [r["success"] for r in _rows(workdir)]
    assert 0 < sum(outcomes) < len(outcomes)


@pytest.mark.parametrize("want_success", [True, False])
def test_recorded_trials_replay_bit_identically(workdir, want_success):
    row = next(r for r in _rows(workdir) if r["success"] is want_success)
    report = replay(find_in_workdir(workdir, row["grasp_id"]))
    assert report.reproduced, (report.stored, report.replayed)


def test_replay_notices_a_tampered_record(workdir, tmp_path):
    copy = tmp_path / "work"
    shutil.copytree(workdir, copy)
    path = trials_dir(copy) / "mesh_can.parquet"
    rows = pq.read_table(path).to_pylist()
    victim = next(r for r in rows if r["success"])
    victim["success"] = False
    victim["failure_reason"] = "no_contact"
    schema = pq.read_schema(path)
    pq.write_table(pa.Table.from_pylist(rows, schema=schema), path)
    assert not replay(find_in_workdir(copy, victim["grasp_id"])).reproduced
    result = CliRunner().invoke(app, ["--quiet", "replay", str(copy), victim["grasp_id"]])
    assert result.exit_code == 1 and "did not reproduce" in result.output
    good = CliRunner().invoke(app, ["--quiet", "replay", str(workdir), victim["grasp_id"]])
    assert good.exit_code == 0 and "reproduced" in good.output
    missing = CliRunner().invoke(app, ["--quiet", "replay", str(workdir), "mesh_can-999999"])
    assert missing.exit_code == 2 and "no grasp" in missing.output


def test_rerun_is_cached(workdir, monkeypatch):
    before = (trials_dir(workdir) / "mesh_can.parquet").read_bytes()

    def no_trials(*args, **kwargs):
        raise AssertionError("simulated again on a cache hit")

    monkeypatch.setattr(object_trials, "run_trial", no_trials)
    summary = build_trials(workdir, SimulateStageConfig().sim_params(), "dlr_hit_2")
    assert all(o.cache_hit for o in summary.outcomes)
    assert (trials_dir(workdir) / "mesh_can.parquet").read_bytes() == before


def test_unknown_trial_parameter_is_a_clear_config_error():
    with pytest.raises(ValueError, match="params.timestep: unknown SimParams field"):
        SimulateStageConfig(params={"timestep": 0.001})
    assert SimulateStageConfig(params={"timestep_s": 0.001}).sim_params().timestep_s == 0.001
    json.dumps(SimulateStageConfig().model_dump(mode="json"))


def test_a_released_grasp_replays_from_the_release_alone(workdir, tmp_path):
    from graspdata.config import parse_config
    from graspdata.release.replay import find_grasp
    from graspdata.release.stage import run_filter_stage, run_release_stage, run_split_stage

    config = parse_config(
        {
            "pipeline": {"name": "replaytest", "stages": ["filter", "split", "release"]},
            "filter": {"min_successes": 1},
            "split": {},
            "release": {},
        }
    )
    work = tmp_path / "work"
    shutil.copytree(workdir, work)
    run_filter_stage(work, config)
    run_split_stage(work, config)
    summary = run_release_stage(work, config, tmp_path / "releases", None)
    release = tmp_path / "releases" / "replaytest" / "1.0.0"
    assert summary is not None and (release / "manifest.json").is_file()
    shutil.rmtree(work)  # nothing of the workdir may be needed any more
    grasp_id = pq.read_table(release / "grasps").column("grasp_id")[0].as_py()
    source = find_grasp(release, grasp_id)
    assert source.hand_dir == release / "hand" and source.object_dir.is_relative_to(release)
    assert replay(source).reproduced


def test_success_is_reported_per_family(workdir):
    from graspdata.sim.stage import format_success_by_family, success_by_family

    rows = _rows(workdir)
    totals = success_by_family(workdir)
    assert totals == {"mesh": (sum(r["success"] for r in rows), len(rows))}
    assert format_success_by_family(totals).startswith(f"mesh {totals['mesh'][0]}/24 (")
    some = sorted({r["object_id"] for r in rows})[:1]  # only the objects a run simulated
    counted = [r for r in rows if r["object_id"] in some]
    assert success_by_family(workdir, some) == {
        "mesh": (sum(r["success"] for r in counted), len(counted))
    }


def test_label_audit_reads_only_the_run_s_objects(workdir, tmp_path):
    """A trial file left by an object that is no longer in the run is not audited."""
    from graspdata.sim.stage import run_label_audit

    work = tmp_path / "work"
    shutil.copytree(workdir, work)
    table = pq.read_table(trials_dir(work) / "mesh_can.parquet")
    ghost = table.set_column(
        table.schema.get_field_index("object_id"), "object_id", pa.array(["gone"] * len(table))
    ).set_column(
        table.schema.get_field_index("grasp_id"),
        "grasp_id",
        pa.array([f"gone-{i}" for i in range(len(table))]),
    )
    pq.write_table(ghost, trials_dir(work) / "gone.parquet")  # its object folder is gone
    params = SimulateStageConfig().sim_params()
    report = run_label_audit(work, params, "dlr_hit_2", 30, seed=1, object_ids={"mesh_can"})
    assert report["n_trials"] == len(table) == 24


def test_an_audit_is_reused_for_the_same_trials_and_removed_when_not_asked(
    workdir, tmp_path, monkeypatch
):
    """audit.json is published with the release: it must describe the trials there are."""
    from typer.testing import CliRunner

    import graspdata.sim.stage as sim_stage
    from graspdata.cli.main import app

    work = tmp_path / "work"
    shutil.copytree(workdir, work)
    (trials_dir(work) / sim_stage.AUDIT_FILE).unlink(missing_ok=True)
    runner = CliRunner()

    def simulate(*extra):
        result = runner.invoke(app, ["--quiet", "simulate", "-w", str(work), "-j", "1", *extra])
        assert result.exit_code == 0, result.output

    simulate("--audit", "3")
    first = json.loads((trials_dir(work) / sim_stage.AUDIT_FILE).read_text())
    assert first["n_trials"] == 3 and sim_stage.AUDIT_KEY in first

    def no_audit(*args, **kwargs):
        raise AssertionError("the same trials were audited again")

    monkeypatch.setattr(sim_stage, "run_label_audit", no_audit)
    simulate("--audit", "3")
    assert json.loads((trials_dir(work) / sim_stage.AUDIT_FILE).read_text()) == first
    simulate()  # all cache hits, no audit asked: the audit of these trials stays valid
    params = read_sim_params(trials_dir(work))

    def key(n_trials, params_sha256=params.params_hash()):
        return sim_stage.audit_key(work, params_sha256, "dlr_hit_2", n_trials, 0)

    report = {k: v for k, v in first.items() if k != sim_stage.AUDIT_KEY}
    assert sim_stage.current_audit(work, key(3)) == report
    assert sim_stage.current_audit(work, key(4)) is None  # a release asking for another size
    monkeypatch.undo()
    simulate("--set", "timestep_s=0.0025")  # other trials: the audit describes none of them
    changed = read_sim_params(trials_dir(work)).params_hash()
    assert sim_stage.current_audit(work, key(3, changed)) is None


def test_label_audit_is_written_and_counted(workdir, tmp_path):
    from graspdata.sim.stage import AUDIT_FILE, run_label_audit

    work = tmp_path / "work"
    shutil.copytree(workdir, work)
    report = run_label_audit(work, SimulateStageConfig().sim_params(), "dlr_hit_2", 6, seed=1)
    assert report["n_trials"] == 6
    assert 0 <= report["n_label_agree"] <= report["n_success_agree"] <= 6
    assert report["audit_timestep_s"] == pytest.approx(report["nominal_timestep_s"] / 2)
    assert json.loads((trials_dir(work) / AUDIT_FILE).read_text()) == report
    hold = report["hold"]
    n_success = sum(r["success"] for r in _rows(workdir))
    assert hold["n_grasps"] == min(6, n_success) > 0
    assert hold["n_held_palm_down"] + len(hold["dropped_palm_down"]) == hold["n_grasps"]
    assert hold["n_held_palm_up"] + len(hold["dropped_palm_up"]) == hold["n_grasps"]
    again = run_label_audit(work, SimulateStageConfig().sim_params(), "dlr_hit_2", 6, seed=1)
    assert again == report  # seeded sample, deterministic physics

    from graspdata.config import parse_config
    from graspdata.release.stage import run_filter_stage, run_release_stage, run_split_stage

    config = parse_config(
        {
            "pipeline": {"name": "audited", "stages": ["filter", "split", "release"]},
            "filter": {},
            "split": {},
            "release": {},
        }
    )
    run_filter_stage(work, config)
    run_split_stage(work, config)
    run_release_stage(work, config, tmp_path / "releases", None)
    manifest = json.loads((tmp_path / "releases/audited/1.0.0/manifest.json").read_text())
    recorded = manifest["simulation"]["label_audit"]
    assert recorded["n_trials"] == 6
    assert recorded["success_agreement_fraction"] == report["success_agreement_fraction"]
    assert recorded["hold"]["n_grasps"] == hold["n_grasps"]
    assert recorded["hold"]["held_fraction_palm_up"] == hold["held_fraction_palm_up"]
    card = (tmp_path / "releases/audited/1.0.0/data_card.md").read_text()
    assert f"- Hold audit: {hold['n_grasps']} random successes" in card


def test_show_grasp_draws_a_picture(workdir, tmp_path):
    from PIL import Image

    grasp_id = next(r for r in _rows(workdir) if r["success"])["grasp_id"]
    png = tmp_path / "grasp.png"
    args = ["--quiet", "show", "grasp", grasp_id, "--from", str(workdir), "--png", str(png)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "settled grasp" in result.output and Image.open(png).size == (960, 320)


def test_a_stage_whose_input_is_missing_is_refused_not_done(workdir, tmp_path):
    """A config that leaves sample out of a fresh workdir: simulate did nothing, said done."""
    from typer.testing import CliRunner

    from graspdata.cli.main import app

    runner = CliRunner()
    empty = tmp_path / "empty"
    empty.mkdir()  # a workdir, but the objects stage never ran in it
    for command in ("sample", "simulate"):
        result = runner.invoke(app, ["--quiet", command, "-w", str(empty), "-j", "1"])
        assert result.exit_code == 2, result.output
        assert f"run the objects stage before {command}" in result.output
    work = tmp_path / "work"
    shutil.copytree(workdir, work)
    shutil.rmtree(work / "candidates")
    result = runner.invoke(app, ["--quiet", "simulate", "-w", str(work), "-j", "1"])
    assert result.exit_code == 2, result.output
    assert "no candidates for any of the 1 usable objects" in result.output
