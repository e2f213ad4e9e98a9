"""The command line as a user drives it (Typer's CliRunner, same process)."""

from __future__ import annotations

import json

import click
import numpy as np
import pytest
import typer
from PIL import Image
from typer.testing import CliRunner

from graspdata.cli.main import app
from tests.conftest import box_mesh, can_mesh, write_mesh

runner = CliRunner()


@pytest.fixture
def meshes(tmp_path):
    root = tmp_path / "meshes"
    write_mesh(root / "can.stl", can_mesh())
    write_mesh(root / "box.obj", box_mesh())
    return root


def _invoke(*args: str):
    return runner.invoke(app, ["--quiet", *args], catch_exceptions=False)


def test_every_command_has_help():
    for command in (
        [],
        ["run"],
        ["objects"],
        ["objects", "build"],
        ["objects", "list"],
        ["objects", "show"],
    ):
        result = runner.invoke(app, [*command, "--help"])
        assert result.exit_code == 0, command
        assert "Usage" in result.output


def _commands(group: click.Command, path: tuple[str, ...] = ()):
    yield path, group
    for name, command in getattr(group, "commands", {}).items():
        yield from _commands(command, (*path, name))


def test_help_texts_are_printed_as_written():
    """Brackets in a help text (``[release] dir``) must not be eaten as markup."""
    root = typer.main.get_command(app)
    checked = 0
    for path, command in _commands(root):
        result = runner.invoke(app, [*path, "--help"], terminal_width=400)
        assert result.exit_code == 0, path
        printed = " ".join(result.output.split())
        for param in command.params:
            text = getattr(param, "help", None)
            if text:
                assert " ".join(text.split()) in printed, (path, param.name)
                checked += 1
    assert checked > 50


def test_build_list_show(tmp_path, meshes):
    work = tmp_path / "work"
    result = _invoke(
        "objects", "build", "mesh-dir", str(meshes), "-w", str(work), "-j", "1", "--points", "128"
    )
    assert result.exit_code == 0, result.output
    assert "2 objects: 2 ok" in result.output
    assert "cached hulls" not in result.output
    fewer = _invoke(
        "objects", "build", "mesh-dir", str(meshes), "-w", str(work), "-j", "1", "--points", "64"
    )  # another point count: new folders, the same hulls
    assert fewer.exit_code == 0, fewer.output
    assert "0 rejected (0 from cache, 2 rebuilt on cached hulls)" in fewer.output
    listing = _invoke("objects", "list", "-w", str(work), "--json")
    ids = [json.loads(line)["object_id"] for line in listing.output.strip().splitlines()]
    assert ids == ["mesh_box", "mesh_can"]
    png = tmp_path / "can.png"
    shown = _invoke(
        "objects", "show", "mesh_can", "-w", str(work), "--png", str(png), "--size", "96"
    )
    assert shown.exit_code == 0, shown.output
    image = Image.open(png)
    assert image.size == (192, 96)
    colours = np.unique(np.asarray(image).reshape(-1, 3), axis=0)
    assert len(colours) > 10  # something was drawn, not a blank frame


def test_strict_turns_a_rejection_into_a_failure(tmp_path, meshes):
    (meshes / "empty.ply").write_bytes(b"")
    args = ["objects", "build", "mesh-dir", str(meshes), "-w", str(tmp_path / "w"), "-j", "1"]
    assert _invoke(*args).exit_code == 0
    strict = _invoke(*args, "--strict")
    assert strict.exit_code == 1
    assert "1 object(s) rejected" in strict.output


def test_unknown_object_and_bad_source_are_clear_errors(tmp_path, meshes):
    assert "no object 'nope'" in _invoke("objects", "show", "nope", "-w", str(tmp_path)).output
    bad = _invoke("objects", "build", "shapenet", "-w", str(tmp_path))
    assert bad.exit_code == 2
    assert "source: Input should be" in bad.output
    missing = _invoke(
        "objects", "build", "mesh-dir", str(tmp_path / "nothing"), "-w", str(tmp_path)
    )
    assert missing.exit_code == 2 and "is not a folder" in missing.output


def test_run_with_a_config_file(tmp_path, meshes):
    config = tmp_path / "mine.toml"
    config.write_text(
        '[pipeline]\nname = "mine"\nstages = ["objects"]\n'
        f'[[objects.sets]]\nsource = "mesh-dir"\npath = "{meshes}"\n'
        "[objects.processing]\npoint_count = 64\n"
    )
    result = _invoke("run", str(config), "-w", str(tmp_path / "w"), "-j", "1")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "w" / "objects" / "objects.parquet").is_file()
    resolved = json.loads((tmp_path / "w" / "pipeline.resolved.json").read_text())
    assert resolved["objects"]["processing"]["point_count"] == 64
    bad = tmp_path / "bad.toml"
    bad.write_text('[pipeline]\nname = "x"\nstages = ["objects"]\nsurprise = 1\n')
    result = _invoke("run", str(bad), "-w", str(tmp_path / "w"))
    assert result.exit_code == 2
    assert "bad.toml: pipeline.surprise: unknown key" in result.output


def test_error_messages_keep_their_square_brackets(tmp_path):
    """A config section in a message (``[release]``) is text, not rich markup."""
    config = tmp_path / "nosection.toml"
    config.write_text('[pipeline]\nname = "x"\nstages = ["release"]\n')
    result = _invoke("run", str(config), "-w", str(tmp_path / "w"))
    assert result.exit_code == 2
    assert "stage 'release' is listed but has no [release] section" in result.output


def test_scales_of_a_folder_reach_the_objects(tmp_path):
    """``objects build mesh-dir --scales`` sizes each file by its own scale."""
    root = tmp_path / "meshes"
    write_mesh(root / "mug" / "model.obj", box_mesh((1.0, 1.0, 2.0)))
    write_mesh(root / "plate.stl", box_mesh((1.0, 1.0, 0.1)))
    scales = tmp_path / "scales.csv"
    scales.write_text("name,scale\nmug/model.obj,0.05\nplate,0.2\n")
    args = ["objects", "build", "mesh-dir", str(root), "-w", str(tmp_path / "w")]
    result = _invoke(*args, "--scales", str(scales), "--points", "64")
    assert result.exit_code == 0, result.output
    listed = [
        json.loads(line)
        for line in _invoke(
            "objects", "list", "-w", str(tmp_path / "w"), "--json"
        ).output.splitlines()
    ]
    extents = {r["name"]: np.round(r["extents_m"], 6).tolist() for r in listed}
    assert extents == {"mug/model": [0.05, 0.05, 0.1], "plate": [0.2, 0.2, 0.02]}
    assert {r["name"]: r["scale"] for r in listed} == {"mug/model": 0.05, "plate": 0.2}
    scales.write_text("name,scale\nmugg,0.05\n")
    typo = _invoke(*args, "--scales", str(scales))
    assert typo.exit_code == 2 and "1 name(s) match no mesh: mugg" in typo.output


def test_the_sample_help_names_every_registered_hand():
    """The help is written out (listing them would import MuJoCo): it must not drift."""
    import inspect

    from graspdata.cli import grasps
    from graspdata.hands import DEFAULT_HAND, available_hands

    option = inspect.signature(grasps.sample).parameters["hand"].default
    assert option.default == DEFAULT_HAND
    assert option.help == f"Hand model (graspdata.hands: {', '.join(available_hands())})."


def test_run_reports_clashing_object_ids_in_one_line(tmp_path):
    meshes = tmp_path / "meshes"
    write_mesh(meshes / "a b.stl", box_mesh())  # both become object id a_b
    write_mesh(meshes / "a_b.stl", can_mesh())
    config = tmp_path / "clash.toml"
    config.write_text(
        '[pipeline]\nname = "clash"\nstages = ["objects"]\n'
        f'[[objects.sets]]\nsource = "mesh-dir"\npath = "{meshes}"\n'
    )
    result = runner.invoke(app, ["--quiet", "run", str(config), "-w", str(tmp_path / "w")])
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    text = " ".join(result.output.split())
    assert "object ids appear more than once: 'mesh_a_b' from" in text
    assert "a b.stl" in text and "a_b.stl" in text


def test_run_reports_a_release_plan_problem_in_one_line(tmp_path):
    config = tmp_path / "rel.toml"
    config.write_text(
        '[pipeline]\nname = "rel"\nstages = ["filter"]\n[filter]\nmin_successes = 1\n'
    )
    result = runner.invoke(app, ["--quiet", "run", str(config), "-w", str(tmp_path / "w")])
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert text.startswith("error: ") and "no object table (run the objects stage first)" in text


def test_a_stage_input_error_is_one_line_in_run(monkeypatch):
    """Any stage's input error (here the Cornell reader's) is exit 2, not a traceback."""
    from graspdata.cornell.benchmarks import BenchmarkError
    from graspdata.cornell.reader import CornellFormatError
    from graspdata.cornell.synth import SynthesisError
    from graspdata.evaluation.predictions import PredictionsError
    from graspdata.evaluation.source import SourceError
    from graspdata.stage import StageInputError

    for error in (BenchmarkError, CornellFormatError, SynthesisError, PredictionsError):
        assert issubclass(error, StageInputError)
    assert issubclass(SourceError, StageInputError)

    def broken(*args, **kwargs):
        raise CornellFormatError("cornell/data/01/pcd0110cpos.txt: 6 coordinate lines")

    monkeypatch.setattr("graspdata.pipeline.run_pipeline", broken)
    result = runner.invoke(app, ["--quiet", "run", "quickstart"])
    assert result.exit_code == 2
    assert "pcd0110cpos.txt: 6 coordinate lines" in result.output
    assert "Traceback" not in result.output


def test_a_stage_input_error_is_one_line_in_a_single_stage_command(monkeypatch, tmp_path, capsys):
    """The single-stage commands share run's handling (a broken hand in `graspdata sample`)."""
    import typer

    from graspdata.cli.common import run_stage_command
    from graspdata.config import load_config
    from graspdata.resources import pipeline_path
    from graspdata.stage import StageInputError

    def broken(*args, **kwargs):
        raise StageInputError("[sample] hand 'myhand': hand.json: palm_site: 'palmx'")

    monkeypatch.setattr("graspdata.pipeline.run_pipeline", broken)
    with pytest.raises(typer.Exit) as stopped:
        run_stage_command(load_config(pipeline_path("quickstart")), "sample", tmp_path)
    assert stopped.value.exit_code == 2
    assert "palm_site: 'palmx'" in capsys.readouterr().err
