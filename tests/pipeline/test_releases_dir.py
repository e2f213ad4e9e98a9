"""Where ``graspdata run`` publishes: ``--releases``, ``[release] dir``, or ``./releases``."""

from __future__ import annotations

import os

from typer.testing import CliRunner

from graspdata.cli.main import app
from tests.pipeline.tiny import tiny_toml, write_meshes

runner = CliRunner()


def _run(config, work, *options):
    result = runner.invoke(
        app, ["--quiet", "run", str(config), "-w", str(work), "-j", "1", *options]
    )
    assert result.exit_code == 0, result.output
    return result.output


def test_releases_go_where_they_are_told_and_the_path_is_printed(tmp_path, monkeypatch):
    meshes = write_meshes(tmp_path / "meshes")
    monkeypatch.chdir(tmp_path)
    plain = tmp_path / "tiny.toml"
    plain.write_text(tiny_toml(meshes))
    output = _run(plain, tmp_path / "work", "--releases", "chosen", "--data-cards", "cards")
    chosen = tmp_path / "chosen" / "tiny" / "1.0.0"
    assert (chosen / "manifest.json").is_file() and (tmp_path / "cards" / "tiny.md").is_file()
    assert f"release: {chosen}" in output.replace("\n", "")
    assert not (tmp_path / "releases").exists()

    folder = tmp_path / "configs"
    folder.mkdir()
    with_dir = folder / "tiny.toml"
    with_dir.write_text(tiny_toml(meshes).replace("[release]\n", '[release]\ndir = "out"\n'))
    _run(with_dir, tmp_path / "work")  # relative to the config file's folder
    configured = folder / "out" / "tiny" / "1.0.0"
    assert (configured / "manifest.json").read_bytes() == (chosen / "manifest.json").read_bytes()

    os.chdir(tmp_path / "meshes")  # the default: ./releases of the current folder
    _run(plain, tmp_path / "work")
    default = tmp_path / "meshes" / "releases" / "tiny" / "1.0.0" / "manifest.json"
    assert default.read_bytes() == (chosen / "manifest.json").read_bytes()
