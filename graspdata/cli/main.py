"""Entry point of the ``graspdata`` command."""

from __future__ import annotations

import importlib
from pathlib import Path

import typer

from graspdata import __version__
from graspdata.cli.common import (
    AddressOption,
    ExecutorOption,
    WorkdirOption,
    WorkersOption,
    configure_logging,
    fail,
    out,
    run_command,
)

app = typer.Typer(
    rich_markup_mode=None,
    name="graspdata",
    help="Generate, publish and stream grasp datasets for continual learning of "
    "anthropomorphic grasping.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

# (command name, module with a Typer ``app``); each stage owns its CLI module.
SUBCOMMANDS: list[tuple[str, str]] = [
    ("objects", "graspdata.cli.objects"),
    ("cornell", "graspdata.cli.cornell"),
    ("tactile", "graspdata.cli.tactile"),
]
for _name, _module in SUBCOMMANDS:
    app.add_typer(importlib.import_module(_module).app, name=_name)

# Modules whose ``register(app)`` adds top-level commands (``graspdata check RELEASE``).
TOP_LEVEL_COMMANDS: list[str] = [
    "graspdata.cli.grasps",
    "graspdata.cli.release",
    "graspdata.cli.evaluate",
    "graspdata.cli.status",
]
for _module in TOP_LEVEL_COMMANDS:
    importlib.import_module(_module).register(app)


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"graspdata {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Show debug messages."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Only warnings and errors; no bars."),
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version."
    ),
) -> None:
    """Global options."""
    configure_logging(-1 if quiet else (1 if verbose else 0))


def _shipped_hint(pipeline: Path | None) -> str:
    """For a missing ``pipelines/quickstart.toml`` (a checkout's path, used outside one):
    the shipped config's name, else nothing."""
    from graspdata.resources import pipeline_path

    if pipeline is None or pipeline.exists() or pipeline.suffix not in ("", ".toml"):
        return ""
    try:
        pipeline_path(pipeline.stem)
    except FileNotFoundError:
        return ""
    return f" (the shipped config of that name is 'graspdata run {pipeline.stem}')"


@app.command()
def run(
    pipeline: Path | None = typer.Argument(
        None,
        help="Pipeline config (TOML) or the name of a shipped one; default: quickstart.",
    ),
    workdir: Path = WorkdirOption,
    workers: int | None = WorkersOption,
    strict: bool = typer.Option(False, "--strict", help="Exit non-zero if any object is rejected."),
    executor: str = ExecutorOption,
    address: str | None = AddressOption,
    chunk_size: int | None = typer.Option(
        None,
        "--chunk-size",
        min=1,
        help="Candidates per simulation task (default: 1/8 of an object's, 10-100); "
        "outputs do not depend on it.",
    ),
    releases: Path | None = typer.Option(
        None,
        "--releases",
        help="Folder to publish releases into: RELEASES/<name>/<version>. Default: the "
        "config's [release] dir, else ./releases of the current folder.",
    ),
    data_cards: Path = typer.Option(
        Path("data_cards"),  # graspdata.release.layout.DEFAULT_DATA_CARDS_DIR
        "--data-cards",
        help="Folder for the data card copies <name>.md (default: ./data_cards).",
    ),
) -> None:
    """Run the stages a pipeline config lists, in order; rerun to resume or update."""
    from graspdata.config import ConfigError, load_config
    from graspdata.release.writer import ReleaseError
    from graspdata.resources import pipeline_path
    from graspdata.runs.summary import summary_tables

    try:
        if pipeline is None:
            path = pipeline_path("quickstart")
        elif not pipeline.exists() and pipeline.suffix == "":
            path = pipeline_path(str(pipeline))
        else:
            path = pipeline
        config = load_config(path)
    except (ConfigError, FileNotFoundError) as error:
        raise fail(str(error) + _shipped_hint(pipeline), code=2) from None
    try:
        summary = run_command(
            config,
            workdir,
            workers,
            executor,
            address,
            chunk_size=chunk_size,
            releases_dir=releases,
            data_cards_dir=data_cards,
        )
    except ReleaseError as error:  # a refused publish: show what the stages before it did
        partial = getattr(error, "partial_summary", None)
        if partial is not None and partial.stage_seconds:
            for table in summary_tables(partial):
                out.print(table)
        raise fail(str(error)) from None
    for table in summary_tables(summary):
        out.print(table)
    for published in summary.published_paths():
        out.print(f"release: {published.resolve()}", soft_wrap=True, highlight=False)
    incomplete = summary.incomplete_message()
    if incomplete is not None:
        raise fail(incomplete)
    if strict and summary.rejected:
        raise fail(f"{summary.rejected} object(s) rejected (--strict)")


def main() -> None:
    """Console-script entry point: SIGTERM stops a run the way Ctrl-C does."""
    from graspdata.runs.signals import stop_on_sigterm

    stop_on_sigterm()
    app()


if __name__ == "__main__":
    main()
