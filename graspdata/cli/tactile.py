"""``graspdata tactile``: seed 002's visual-tactile trials: run, show, export."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from graspdata.cli.common import (
    PUBLISH_RELEASES_HELP,
    AddressOption,
    ExecutorOption,
    WorkdirOption,
    WorkersOption,
    error_text,
    fail,
    out,
    refuse_release_output,
    run_stage_command,
)

if TYPE_CHECKING:
    from graspdata.config import PipelineConfig

app = typer.Typer(
    rich_markup_mode=None,
    help="Visual-tactile grasp trials (seed 002): simulate and publish, show a trial, export.",
    no_args_is_help=True,
)
ReleasesOption = typer.Option(
    Path("releases"), "--releases", help="RELEASES folder to search for the trial."
)
PublishReleasesOption = typer.Option(None, "--releases", help=PUBLISH_RELEASES_HELP)


def _config(workdir: Path, config: Path | None) -> PipelineConfig:
    """``--config`` (a TOML file or a shipped name), else WORKDIR/pipeline.resolved.json."""
    from graspdata.config import ConfigError, load_config, parse_config
    from graspdata.resources import pipeline_path

    try:
        if config is not None:
            path = config if config.exists() or config.suffix else pipeline_path(str(config))
            loaded = load_config(path)
        else:
            resolved = workdir / "pipeline.resolved.json"
            if not resolved.is_file():
                raise ConfigError(f"{resolved}: missing; pass --config (e.g. visual-tactile)")
            loaded = parse_config(json.loads(resolved.read_text()), origin=str(resolved))
    except (ConfigError, FileNotFoundError) as error:
        raise fail(str(error), code=2) from None
    if loaded.tactile is None:
        raise fail(f"pipeline {loaded.pipeline.name!r} has no [tactile] section", code=2)
    return loaded


@app.command("run")
def run_command(
    workdir: Path = WorkdirOption,
    config: Path | None = typer.Option(
        None, "--config", "-c", help="Pipeline config (TOML or shipped name)."
    ),
    workers: int | None = WorkersOption,
    releases: Path | None = PublishReleasesOption,
    data_cards: Path = typer.Option(Path("data_cards"), "--data-cards", help="Card copies."),
    no_publish: bool = typer.Option(False, "--no-publish", help="Simulate only, no release."),
    executor_kind: str = ExecutorOption,
    address: str | None = AddressOption,
) -> None:
    """Run the config's tactile trials on WORKDIR's objects (cached) and publish them."""
    from graspdata.release.writer import ReleaseError

    settings = _config(workdir, config)
    try:
        result = run_stage_command(
            settings,
            "tactile",
            workdir,
            workers,
            executor_kind,
            address,
            releases_dir=releases,
            data_cards_dir=data_cards,
            options={"publish": not no_publish, "report_failures": True},
        )
    except (ValueError, ReleaseError) as error:
        raise fail(str(error), code=2) from None
    trials = result.trials
    for name, error in trials.failures.items():
        out.print(f"failed {name}: {error}", soft_wrap=True, highlight=False)
    rate = trials.simulated_trials / trials.simulated_seconds if trials.simulated_seconds else 0.0
    out.print(
        f"{trials.n_trials} trials, {trials.n_success} successful "
        f"({trials.simulated_trials} simulated, {rate:.2f} trials/s per job)",
        soft_wrap=True,
        highlight=False,
    )
    if result.release is not None:
        state = "already published" if result.release.already_published else "published"
        out.print(
            f"{state} {result.release.path}; content sha256 {result.release.content_sha256}",
            soft_wrap=True,
            highlight=False,
        )
    if trials.failures:
        raise typer.Exit(1)


@app.command("show")
def show_command(
    trial_id: str = typer.Argument(..., help="A trial_id of trials.parquet."),
    png: Path = typer.Option(..., "--png", help="PNG file to write."),
    release: Path | None = typer.Option(
        None, "--release", help="The release folder (default: search --releases)."
    ),
    releases: Path = ReleasesOption,
) -> None:
    """Draw both camera views and the tactile sequence of a trial, slip onset marked."""
    from graspdata.tactile.show import find_trial, render_trial_png, tactile_releases
    from graspdata.tactile.stream import TactileReleaseError

    refuse_release_output(png)
    try:
        candidates = [release] if release is not None else tactile_releases(releases)
        folder, _ = find_trial(candidates, trial_id)
        written = render_trial_png(folder, trial_id, png)
    except (KeyError, TactileReleaseError) as error:
        raise fail(error_text(error), code=2) from None
    out.print(f"wrote {written} ({folder})", soft_wrap=True, highlight=False)


@app.command("export")
def export_command(
    release: Path = typer.Argument(..., help="A visual-tactile release folder."),
    out_dir: Path = typer.Argument(..., help="Folder for <object>/<a_b>/<direction>/<trial>/."),
    split: str | None = typer.Option(None, "--split", help="Only train or only test."),
) -> None:
    """Write the trials in the layout of the Tsinghua visual-tactile dataset."""
    from graspdata.tactile.stream import TactileReleaseError
    from graspdata.tactile.tsinghua import export_tsinghua

    refuse_release_output(out_dir)
    try:
        written = export_tsinghua(release, out_dir, split)
    except (TactileReleaseError, ValueError) as error:
        raise fail(str(error), code=2) from None
    out.print(f"wrote {len(written)} trial folders to {out_dir}", soft_wrap=True, highlight=False)
