"""Ordinary command-line mistakes give one line ``error: ...`` (exit 2), not a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from graspdata.cli.main import app
from graspdata.console import out
from graspdata.resources import pipeline_path

runner = CliRunner()


def _invoke(*args: object):
    return runner.invoke(app, ["--quiet", *map(str, args)], catch_exceptions=False)


def _one_line_error(result, code: int = 2) -> str:
    """The output of a failed command, which must be a single ``error:`` line."""
    assert result.exit_code == code, result.output
    assert result.output.startswith("error: ") and result.output.count("\n") == 1, result.output
    return result.output


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, Path]:
    """A real object workdir with synthetic trials, and its release of successes only."""
    from graspdata.release.stage import run_release_stage
    from tests.release.conftest import CANDIDATES, release_config
    from tests.release.synthetic import build_object_workdir, write_synthetic_trials

    root = tmp_path_factory.mktemp("cli")
    build_object_workdir(root / "work", root / "meshes")
    write_synthetic_trials(root / "work", CANDIDATES, seed=11)
    summary = run_release_stage(
        root / "work", release_config(), root / "releases", root / "data_cards"
    )
    return root / "work", summary.path


def _publish_into(monkeypatch) -> None:
    """Stop the run where it starts and report where it would publish."""
    from graspdata.pipeline import releases_folder
    from graspdata.stage import StageInputError

    def stop(config, workdir, releases_dir=None, **kwargs):
        raise StageInputError(f"publish into {releases_folder(config, releases_dir)}")

    monkeypatch.setattr("graspdata.pipeline.run_pipeline", stop)


# 1. diff


def test_diff_of_a_missing_folder_or_another_kind_of_release_is_one_line(tmp_path):
    missing = _one_line_error(_invoke("diff", tmp_path / "nope", tmp_path / "nope2"))
    assert "nope: not a folder" in missing
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "manifest.json").write_text(json.dumps({"kind": "cornell"}))
    foreign = _one_line_error(_invoke("diff", tmp_path / "a", tmp_path / "b"))
    assert "a 'cornell' release, not a grasp release" in foreign


# 2. simulate --set


def test_simulate_set_without_equals_is_one_line(tmp_path):
    result = _invoke("simulate", "-w", tmp_path, "--set", "foo")
    assert "--set expects key=value, got 'foo'" in _one_line_error(result)


# 3. --releases defaults to the config's [release] dir


def test_release_publishes_into_the_configs_release_dir(tmp_path, monkeypatch):
    _publish_into(monkeypatch)
    config = tmp_path / "conf" / "mine.toml"
    config.parent.mkdir()
    config.write_text(
        '[pipeline]\nname = "mine"\nstages = ["filter", "split", "release"]\n'
        '[filter]\n[split]\n[release]\ndir = "published"\n'
    )
    (tmp_path / "w").mkdir()
    args = ("release", "-w", tmp_path / "w", "-c", config)
    result = _invoke(*args)
    assert f"publish into {tmp_path / 'conf' / 'published'}" in _one_line_error(result)
    given = _invoke(*args, "--releases", tmp_path / "elsewhere")
    assert f"publish into {tmp_path / 'elsewhere'}" in _one_line_error(given)
    config.write_text(config.read_text().replace('dir = "published"\n', ""))
    assert "publish into releases\n" in _one_line_error(_invoke(*args))
    help_text = " ".join(
        runner.invoke(app, ["release", "--help"], terminal_width=200).output.split()
    )
    assert "Default: the config's [release] dir (relative to the config file)" in help_text


def test_tactile_run_publishes_into_the_configs_release_dir(tmp_path, monkeypatch):
    _publish_into(monkeypatch)
    config = tmp_path / "conf" / "vt.toml"
    config.parent.mkdir()
    config.write_text(pipeline_path("visual-tactile").read_text() + '\n[release]\ndir = "pub"\n')
    (tmp_path / "w").mkdir()
    result = _invoke("tactile", "run", "-w", tmp_path / "w", "-c", config)
    assert f"publish into {tmp_path / 'conf' / 'pub'}" in _one_line_error(result)


# 4. and 5. KeyError messages keep their quotes; replay explains what a release holds


def test_replay_of_a_grasp_a_release_does_not_hold_explains_why(built):
    workdir, release = built
    trials = pq.read_table(workdir / "trials" / "mesh_round_can.parquet")
    failed = trials.filter(pc.invert(trials.column("success"))).column("grasp_id")[0].as_py()
    text = " ".join(_one_line_error(_invoke("replay", release, failed)).split())
    assert f"no grasp '{failed}';" in text
    assert "failed trials are not released" in text and "trials of the workdir" in text
    no_index = " ".join(_one_line_error(_invoke("replay", release, "mesh_round_can")).split())
    assert "'mesh_round_can' is not a grasp id of the form <object_id>-<index>" in no_index
    elsewhere = " ".join(_one_line_error(_invoke("replay", release, "nope-000001")).split())
    assert "object 'nope' has no released grasps" in elsewhere
    assert "failed trials" not in elsewhere  # not in the release at all: no workdir hint


def test_replay_and_show_grasp_of_a_missing_workdir_say_so(tmp_path):
    nowhere = tmp_path / "nowhere"
    replayed = _one_line_error(_invoke("replay", nowhere, "ycbl_025_mug_00-000003"))
    assert f"{nowhere}: no such workdir or release" in replayed
    shown = _invoke("show", "grasp", "x-000001", "--png", tmp_path / "x.png", "--from", nowhere)
    assert f"{nowhere}: no such workdir or release" in _one_line_error(shown)


def test_tactile_show_keeps_the_quotes_of_a_key_error(tmp_path, monkeypatch):
    def missing(releases, trial_id):
        raise KeyError(f"no trial {trial_id!r}")

    monkeypatch.setattr("graspdata.tactile.show.find_trial", missing)
    result = _invoke("tactile", "show", "t1", "--png", tmp_path / "t.png", "--releases", tmp_path)
    assert _one_line_error(result) == "error: no trial 't1'\n"


# 6. objects list


def test_objects_list_of_a_missing_workdir_or_table_is_one_line(tmp_path):
    missing = _one_line_error(_invoke("objects", "list", "-w", tmp_path / "nowhere"))
    assert "nowhere: no such workdir" in missing
    no_table = _one_line_error(_invoke("objects", "list", "-w", tmp_path))
    assert "no object table" in no_table


def test_objects_list_keeps_the_object_id_whole_when_narrow(built, monkeypatch):
    workdir, _ = built
    monkeypatch.setattr(out, "_width", 50)
    result = _invoke("objects", "list", "-w", workdir)
    assert result.exit_code == 0, result.output
    for object_id in ("mesh_boxes_small_box", "mesh_boxes_flat_box", "mesh_round_can"):
        assert object_id in result.output


# 7. cornell synth --overwrite


def test_cornell_synth_into_a_full_folder_names_the_flag(tmp_path, monkeypatch):
    from graspdata.cornell.writer import CornellWriter

    def synthesize(objects, out_dir, images, seed, overwrite=False, show_progress=False):
        CornellWriter(out_dir, overwrite=overwrite)  # the check the real synthesis makes
        raise AssertionError("the folder is not empty")

    monkeypatch.setattr("graspdata.cornell.synth.synthesize", synthesize)
    full = tmp_path / "out"
    full.mkdir()
    (full / "old.txt").write_text("x")
    result = _invoke("cornell", "synth", "--objects", tmp_path, "--out", full)
    text = _one_line_error(result)
    assert "not empty; pass --overwrite to replace it" in text and "=True" not in text


# 8. run with a checkout's path outside a checkout


def test_run_of_a_missing_checkout_path_names_the_shipped_config(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = _invoke("run", "pipelines/quickstart.toml", "-w", tmp_path / "w")
    text = _one_line_error(result)
    assert "no such file (the shipped config of that name is 'graspdata run quickstart')" in text
    other = _one_line_error(_invoke("run", "mine.toml", "-w", tmp_path / "w"))
    assert "shipped config" not in other


def test_a_folder_the_run_cannot_write_is_one_line(built, tmp_path, monkeypatch):
    work, _ = built

    def refuse(parent, name):
        raise PermissionError(13, "Permission denied", str(parent / f".{name}.tmp"))

    monkeypatch.setattr("graspdata.release.publish.staging_dir", refuse)  # root ignores chmod
    result = _invoke("release", "-w", work, "--releases", tmp_path / "ro", "--version", "9.0.0")
    assert "not writable (Permission denied)" in _one_line_error(result)
