"""``graspdata objects``: build, list and inspect object sets."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Column, Table

from graspdata.cli.common import (
    AddressOption,
    ExecutorOption,
    WorkdirOption,
    WorkersOption,
    fail,
    out,
    run_stage_command,
)

app = typer.Typer(
    rich_markup_mode=None,
    help="Build object sets (procedural or from mesh folders) and inspect them.",
)

SOURCES = ("ycb-like", "egad-like", "ycb-dir", "egad-dir", "mesh-dir")


@app.command()
def build(
    source: str = typer.Argument(..., help=f"One of: {', '.join(SOURCES)}."),
    path: Path | None = typer.Argument(None, help="Folder for ycb-dir, egad-dir and mesh-dir."),
    workdir: Path = WorkdirOption,
    count: int | None = typer.Option(
        None, "--count", "-n", min=1, help="Objects to build (egad-like: a training set of N)."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of procedural sources."),
    cells: str | None = typer.Option(
        None, "--cells", help="egad-like evaluation cells, comma-separated (e.g. A0,C3,G6)."
    ),
    units: str = typer.Option("auto", "--units", help="Source units: auto, m, cm or mm."),
    scale: float | None = typer.Option(
        None,
        "--scale",
        help="Multiply every file's coordinates by this to get metres (overrides --units).",
    ),
    scales: Path | None = typer.Option(
        None,
        "--scales",
        help="CSV (name,scale) or JSON {name: scale} of per-file scales (ShapeNet, ACRONYM).",
    ),
    density: float = typer.Option(500.0, "--density", help="kg/m3 when no mass is known."),
    points: int = typer.Option(2048, "--points", min=16, help="Surface points per object."),
    sampling: str = typer.Option("farthest", "--sampling", help="uniform or farthest."),
    workers: int | None = WorkersOption,
    strict: bool = typer.Option(False, "--strict", help="Exit non-zero if any object is rejected."),
    executor_kind: str = ExecutorOption,
    address: str | None = AddressOption,
) -> None:
    """Build one object set into WORKDIR/objects (cached: reruns redo nothing)."""
    from graspdata.config import ConfigError, parse_config

    data = {
        "pipeline": {"name": "objects-build", "seed": seed, "stages": ["objects"]},
        "objects": {
            "sets": [
                {
                    "source": source,
                    **({"path": str(path)} if path is not None else {}),
                    **({"count": count} if count is not None else {}),
                    **({"cells": cells.split(",")} if cells else {}),
                    **({"scale": scale} if scale is not None else {}),
                    **({"scales": str(scales)} if scales is not None else {}),
                    "seed": seed,
                }
            ],
            "processing": {
                "units": units,
                "density_kg_m3": density,
                "point_count": points,
                "point_sampling": sampling,
            },
        },
    }
    try:
        config = parse_config(data, origin="command line", base_dir=Path.cwd())
    except ConfigError as error:
        raise fail(str(error), code=2) from None
    try:  # merge: the table keeps the objects of other sets already in the workdir
        summary = run_stage_command(
            config, "objects", workdir, workers, executor_kind, address, options={"merge": True}
        )
    except (FileNotFoundError, ValueError) as error:
        raise fail(str(error), code=2) from None
    counts = summary.status_counts
    message = (
        f"{len(summary.records)} objects: {counts['ok']} ok, {counts['repaired']} repaired, "
        f"{counts['rejected']} rejected ({summary.cache_hits} from cache"
        + (f", {summary.hulls_cached} rebuilt on cached hulls" if summary.hulls_cached else "")
        + f") in {summary.seconds:.1f} s -> {summary.table}"
    )
    out.print(message, soft_wrap=True, highlight=False)
    if strict and summary.rejected:
        raise fail(f"{summary.rejected} object(s) rejected (--strict)")


def _format_cell(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "×".join(_format_cell(v) for v in value)
    return "" if value is None else str(value)


@app.command("list")
def list_objects(
    workdir: Path = WorkdirOption,
    status: str | None = typer.Option(None, "--status", help="Only ok, repaired or rejected."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON lines instead of a table."),
) -> None:
    """List the objects of a workdir's object table."""
    from graspdata.objects.table import read_records, table_path

    if not workdir.is_dir():
        raise fail(f"{workdir}: no such workdir", code=2)
    if not table_path(workdir).is_file():
        raise fail(f"{table_path(workdir)}: no object table (build objects first)", code=2)
    records = [r for r in read_records(workdir) if status is None or r["status"] == status]
    if as_json:
        for record in records:
            typer.echo(json.dumps(record))
        return
    # the id is what a user copies into the next command: never cut or wrapped
    id_width = max((len(r["object_id"]) for r in records), default=len("object_id"))
    table = Table(
        Column("object_id", no_wrap=True, min_width=id_width),
        *("family", "source", "status", "extents_m", "mass_kg", "hulls", "note"),
    )
    for r in records:
        table.add_row(
            r["object_id"],
            r["family"],
            r["source"],
            r["status"],
            _format_cell(r["extents_m"]),
            _format_cell(r["mass_kg"]),
            _format_cell(r["n_hulls"]),
            r["error"] or "",
        )
    out.print(table)


@app.command()
def show(
    object_id: str = typer.Argument(..., help="An object_id from `graspdata objects list`."),
    workdir: Path = WorkdirOption,
    png: Path | None = typer.Option(None, "--png", help="Render mesh and hulls to this PNG."),
    size: int = typer.Option(480, "--size", min=64, max=2048, help="Panel size in pixels."),
) -> None:
    """Print one object's record; with --png, render its mesh and hulls."""
    from graspdata.objects.table import read_records
    from graspdata.workdir import objects_dir

    record = next((r for r in read_records(workdir) if r["object_id"] == object_id), None)
    if record is None:
        raise fail(f"no object {object_id!r} in {workdir}")
    typer.echo(json.dumps(record, indent=2))
    if png is not None:
        if record["status"] == "rejected":
            raise fail(f"{object_id} was rejected ({record['error']}); nothing to render")
        from graspdata.objects.render import render_object_png

        render_object_png(objects_dir(workdir) / object_id, png, size=size)
        out.print(f"wrote {png}")
