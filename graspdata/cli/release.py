"""Dataset commands: filter, split, release, check, export, import and diff.

They are top-level commands (``graspdata check RELEASE``), registered on the main app
by ``register``. Settings come from ``--config`` (a TOML file or a shipped pipeline
name), else the workdir's ``pipeline.resolved.json``, else the defaults; options
override single keys and are validated like the config file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from graspdata.cli.common import (
    PUBLISH_RELEASES_HELP,
    WorkdirOption,
    fail,
    out,
    refuse_release_output,
    run_stage_command,
)

if TYPE_CHECKING:
    from graspdata.config import PipelineConfig

ConfigOption = typer.Option(
    None,
    "--config",
    "-c",
    help="Pipeline config (TOML or shipped name); default: WORKDIR/pipeline.resolved.json.",
)
JsonOption = typer.Option(False, "--json", help="Print machine-readable JSON.")


def _config(
    workdir: Path, config: Path | None, overrides: dict[str, dict[str, Any]]
) -> PipelineConfig:
    """The stage config with command-line overrides applied and validated."""
    from graspdata.config import ConfigError, parse_config
    from graspdata.release.plan import PlanError
    from graspdata.release.stage import load_stage_config

    try:
        loaded = load_stage_config(workdir, config)
        data = loaded.resolved()
        for section, values in overrides.items():
            data[section].update({k: v for k, v in values.items() if v is not None})
        parsed = parse_config(data, origin="command line")
    except (ConfigError, PlanError, FileNotFoundError) as error:
        raise fail(str(error), code=2) from None
    if loaded.release is None or loaded.release.dir is None or parsed.release is None:
        return parsed
    # [release] dir is left out of the resolved data (no part of the content): keep it
    release = parsed.release.model_copy(update={"dir": loaded.release.dir})
    return parsed.model_copy(update={"release": release})


def _ratios(text: str | None) -> dict[str, float] | None:
    if text is None:
        return None
    parts = text.split(":")
    try:
        train, val, test = (float(p) for p in parts)
    except ValueError:
        raise fail(f"--ratios {text!r}: expected TRAIN:VAL:TEST such as 6:2:2", code=2) from None
    return {"train": train, "val": val, "test": test}


def filter_command(
    workdir: Path = WorkdirOption,
    config: Path | None = ConfigOption,
    min_successes: int | None = typer.Option(
        None, "--min-successes", help="Successful grasps an object needs."
    ),
    min_yield: float | None = typer.Option(
        None, "--min-yield", help="Successes / candidates an object needs (0-1)."
    ),
    as_json: bool = JsonOption,
) -> None:
    """Decide which objects enter the release; write WORKDIR/dataset/objects.parquet."""
    settings = _config(
        workdir, config, {"filter": {"min_successes": min_successes, "min_yield": min_yield}}
    )
    result = run_stage_command(settings, "filter", workdir)
    if as_json:
        decisions = [{**d.__dict__, "yield": d.yield_fraction} for d in result.decisions]
        typer.echo(json.dumps({"kept": result.kept_ids, "decisions": decisions}))
        return
    for line in result.report_lines():
        out.print(line, soft_wrap=True, highlight=False)


def split_command(
    workdir: Path = WorkdirOption,
    config: Path | None = ConfigOption,
    ratios: str | None = typer.Option(None, "--ratios", help="train:val:test, e.g. 6:2:2."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Split seed."),
    include_failures: bool | None = typer.Option(
        None,
        "--include-failures/--successes-only",
        help="Release failed trials too (stratified split); default from the config.",
    ),
) -> None:
    """Assign the kept objects' grasps to splits; write WORKDIR/dataset/splits.parquet."""
    overrides = {"ratios": _ratios(ratios), "seed": seed, "include_failures": include_failures}
    settings = _config(workdir, config, {"split": overrides})
    summary = run_stage_command(settings, "split", workdir)
    counts = ", ".join(f"{name} {n}" for name, n in summary.per_split.items())
    out.print(
        f"{summary.objects} objects: {counts} -> {summary.table}", soft_wrap=True, highlight=False
    )


def release_command(
    workdir: Path = WorkdirOption,
    config: Path | None = ConfigOption,
    name: str | None = typer.Option(None, "--name", help="Release name (default: pipeline name)."),
    version: str | None = typer.Option(None, "--version", help="Semantic version to publish."),
    force: str | None = typer.Option(
        None,
        "--force",
        metavar="NEW_VERSION",
        help="Publish under NEW_VERSION when the configured version exists (must be new).",
    ),
    releases: Path | None = typer.Option(None, "--releases", help=PUBLISH_RELEASES_HELP),
    data_cards: Path = typer.Option(
        Path("data_cards"), "--data-cards", help="Folder for the data card copy <name>.md."
    ),
) -> None:
    """Publish RELEASES/<name>/<version>/ (immutable; checked before it appears)."""
    from graspdata.release.writer import ReleaseError

    settings = _config(workdir, config, {"release": {"name": name, "version": version}})
    try:
        summary = run_stage_command(
            settings,
            "release",
            workdir,
            releases_dir=releases,
            data_cards_dir=data_cards,
            options={"force_version": force},
        )
    except ReleaseError as error:
        raise fail(str(error)) from None
    counts = summary.counts
    state = "already published, identical:" if summary.already_published else "published"
    out.print(
        f"{state} {summary.path}: {counts['objects_kept']}/{counts['objects_total']} objects, "
        f"{counts['grasps']['train']}/{counts['grasps']['val']}/{counts['grasps']['test']} "
        f"train/val/test grasps; content sha256 {summary.content_sha256}",
        soft_wrap=True,
        highlight=False,
    )


def check_command(
    release: Path = typer.Argument(..., help="A release folder RELEASES/<name>/<version>."),
    as_json: bool = JsonOption,
) -> None:
    """Verify a release; exit 0 only when every check passes."""
    from graspdata.checks import check_release

    if not release.is_dir():
        raise fail(f"{release}: not a folder", code=2)
    report = check_release(release)
    if as_json:
        typer.echo(json.dumps(report.to_json(), indent=2))
    else:
        for line in report.lines():
            out.print(line, soft_wrap=True, highlight=False)
        verdict = "ok" if report.ok else f"{len(report.problems)} problem(s)"
        out.print(f"{release}: {verdict}", soft_wrap=True, highlight=False)
    if not report.ok:
        raise typer.Exit(1)


def diff_command(
    a: Path = typer.Argument(..., help="The older release folder."),
    b: Path = typer.Argument(..., help="The newer release folder."),
    as_json: bool = JsonOption,
) -> None:
    """Report what changed between two releases; exit 1 when they differ."""
    from graspdata.release.diff import diff_releases
    from graspdata.release.reader import ReleaseFormatError

    try:
        result = diff_releases(a, b)
    except (FileNotFoundError, ReleaseFormatError) as error:
        raise fail(str(error), code=2) from None
    if as_json:
        typer.echo(json.dumps(result.to_json(), indent=2))
    else:
        for line in result.lines():
            out.print(line, soft_wrap=True, highlight=False)
    if not result.identical:
        raise typer.Exit(1)


export_app = typer.Typer(
    rich_markup_mode=None, help="Export a release to other formats.", no_args_is_help=True
)
import_app = typer.Typer(
    rich_markup_mode=None, help="Import grasps from other formats.", no_args_is_help=True
)


@export_app.command("hdf5")
def export_hdf5_command(
    release: Path = typer.Argument(..., help="A release folder."),
    out_dir: Path = typer.Argument(..., help="Folder for <object_id>.h5 files."),
) -> None:
    """One ACRONYM-style HDF5 file per kept object (grasps/transforms, qualities, object)."""
    from graspdata.release.interop import InteropError, export_hdf5

    refuse_release_output(out_dir)
    try:
        written = export_hdf5(release, out_dir)
    except InteropError as error:
        raise fail(str(error), code=2) from None
    out.print(f"wrote {len(written)} files to {out_dir}", soft_wrap=True, highlight=False)


@import_app.command("hdf5")
def import_hdf5_command(
    source: Path = typer.Argument(..., help="An exported .h5 file or a folder of them."),
    target: Path = typer.Argument(..., help="Parquet file to write (release grasp schema)."),
) -> None:
    """Read exported HDF5 files back into one grasp table."""
    from graspdata.atomic import atomic_path
    from graspdata.release.grasp_files import write_grasp_table
    from graspdata.release.interop import InteropError, import_hdf5

    refuse_release_output(target)
    paths = sorted(source.glob("*.h5")) if source.is_dir() else [source]
    try:
        table = import_hdf5(paths)
    except InteropError as error:
        raise fail(str(error), code=2) from None
    with atomic_path(target) as tmp:
        write_grasp_table(tmp, table)
    out.print(
        f"read {table.num_rows} grasps from {len(paths)} files -> {target}",
        soft_wrap=True,
        highlight=False,
    )


def register(app: typer.Typer) -> None:
    """Add the dataset commands to the top level of ``app``."""
    app.command("filter")(filter_command)
    app.command("split")(split_command)
    app.command("release")(release_command)
    app.command("check")(check_command)
    app.command("diff")(diff_command)
    app.add_typer(export_app, name="export")
    app.add_typer(import_app, name="import")
