"""Pipeline configs: the shipped ones load; bad ones get a one-line error naming the key."""

from __future__ import annotations

from pathlib import Path

import pytest

from graspdata.config import ConfigError, load_config, parse_config
from graspdata.resources import pipeline_path, pipelines_dir


def _minimal() -> dict:
    return {
        "pipeline": {"name": "t", "stages": ["objects"]},
        "objects": {"sets": [{"source": "ycb-like", "count": 2}]},
    }


@pytest.mark.parametrize("path", sorted(pipelines_dir().glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_pipeline_loads(path):
    assert load_config(path).pipeline.name == path.stem


def test_quickstart_is_found_by_name():
    assert pipeline_path("quickstart").name == "quickstart.toml"
    with pytest.raises(FileNotFoundError, match="available: .*quickstart"):
        pipeline_path("nope")


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (
            lambda d: d["objects"]["sets"][0].update(cuont=3),
            r"objects\.sets\[0\]\.cuont: unknown key",
        ),
        (
            lambda d: d["objects"].update(processing={"coacd": {"treshold": 0.1}}),
            r"objects\.processing\.coacd\.treshold: unknown key",
        ),
        (
            lambda d: d["objects"]["sets"][0].update(count=0),
            r"objects\.sets\[0\]\.count: Input should be greater",
        ),
        (
            lambda d: d["objects"]["sets"][0].update(source="shapenet"),
            r"objects\.sets\[0\]\.source: Input should be",
        ),
        (
            lambda d: d["objects"]["sets"][0].update(source="mesh-dir"),
            r"objects\.sets\[0\]: source 'mesh-dir' needs a path",
        ),
        (lambda d: d.pop("objects"), r"stage 'objects' is listed but has no \[objects\] section"),
        (lambda d: d["pipeline"].pop("name"), r"pipeline\.name: required key is missing"),
        (  # not read as 1: a switch is not a number
            lambda d: d["objects"]["sets"][0].update(count=True),
            r"objects\.sets\[0\]: count: expected a number, got True",
        ),
        (
            lambda d: d["objects"]["sets"][0].update(count="3"),
            r"objects\.sets\[0\]: count: expected a number, got '3'",
        ),
        (
            lambda d: d.update(
                pipeline={"name": "x", "stages": ["objects", "sample", "simulate"]},
                sample={},
                simulate={"penetration": 0},
            ),
            r"simulate: penetration: expected true or false, got 0",
        ),
        (
            lambda d: d.update(
                pipeline={"name": "x", "stages": ["objects", "sample", "simulate"]},
                sample={},
                simulate={"params": {"timestep_s": "nan"}},
            ),
            r"SimParams\.timestep_s must be a finite number, got 'nan'",
        ),
        (
            lambda d: d["objects"]["sets"][0].update(source="egad-like", cells=["A0", "Z9"]),
            r"objects\.sets\[0\]: cells: 'Z9' is not an egad-like evaluation cell",
        ),
    ],
)
def test_bad_config_names_the_key(mutate, message):
    data = _minimal()
    mutate(data)
    with pytest.raises(ConfigError, match=message) as info:
        parse_config(data, origin="bad.toml")
    assert str(info.value).startswith("bad.toml: ")
    assert "\n" not in str(info.value)


def test_relative_paths_resolve_against_the_config_file(tmp_path):
    config_file = tmp_path / "sub" / "p.toml"
    config_file.parent.mkdir()
    config_file.write_text(
        '[pipeline]\nname = "p"\nstages = ["objects"]\n'
        '[[objects.sets]]\nsource = "mesh-dir"\npath = "meshes"\n'
    )
    config = load_config(config_file)
    assert config.objects.sets[0].path == (tmp_path / "sub" / "meshes").resolve()


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[pipeline\n")
    with pytest.raises(ConfigError, match="bad.toml: not valid TOML"):
        load_config(bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_config(Path(tmp_path / "missing.toml"))
    with pytest.raises(ConfigError, match="a folder, not a pipeline config file"):
        load_config(tmp_path)
    latin = tmp_path / "latin.toml"
    latin.write_bytes('[pipeline]\nname = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(ConfigError, match="latin.toml: not UTF-8 text"):
        load_config(latin)


def test_a_folder_set_that_cannot_be_read_is_one_line_before_any_build(tmp_path):
    from graspdata.objects.stage import ObjectSetError, enumerate_sets

    config = parse_config(
        {
            "pipeline": {"name": "p", "stages": ["objects"]},
            "objects": {"sets": [{"source": "mesh-dir", "path": str(tmp_path / "nope")}]},
        },
        origin="p.toml",
    )
    with pytest.raises(ObjectSetError, match="nope is not a folder"):
        enumerate_sets(config.objects, seed=0)


def test_a_release_records_only_the_sections_its_stages_read():
    """Changing another stage's section (Cornell's benchmarks, the evaluation) must not
    change what the grasp release records, or republishing it would be refused."""
    config = load_config(pipeline_path("quickstart"))
    grasps = config.resolved_for("release")
    assert set(grasps) == {
        "pipeline",
        "objects",
        "sample",
        "simulate",
        "filter",
        "split",
        "release",
    }
    assert "cornell" not in grasps["pipeline"]["stages"]
    assert set(config.resolved_for("cornell")) == {"pipeline", "objects", "cornell"}
    assert set(config.resolved_for("tactile")) == {"pipeline", "objects", "tactile"}
    data = config.resolved()
    data["cornell"]["benchmarks"] = ["shape"]
    data["pipeline"]["stages"] = [s for s in data["pipeline"]["stages"] if s != "tactile"]
    data["sample"]["candidates_per_object"] += 1
    changed = parse_config(data, origin="test")
    assert changed.resolved_for("tactile") == config.resolved_for("tactile") | {
        "pipeline": {**config.resolved_for("tactile")["pipeline"], "stages": ["objects"]}
    }
    assert changed.resolved_for("cornell") != config.resolved_for("cornell")
    assert changed.resolved_for("release") != grasps  # the sample section is the release's
    data["sample"]["candidates_per_object"] -= 1
    assert parse_config(data, origin="test").resolved_for("release") == grasps


def test_a_workdir_that_is_a_file_is_one_line(tmp_path):
    from graspdata.pipeline import run_pipeline
    from graspdata.stage import StageInputError

    taken = tmp_path / "work"
    taken.write_text("not a folder")
    config = load_config(pipeline_path("quickstart"))
    with pytest.raises(StageInputError, match="the workdir is a file, not a folder"):
        run_pipeline(config, taken, workers=1, show_progress=False)
