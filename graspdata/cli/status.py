"""``graspdata status WORKDIR``: what a rerun of ``graspdata run`` would still do."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from graspdata.cli.common import fail, out


def status_command(
    workdir: Path = typer.Argument(..., help="The workdir of a graspdata run."),
    releases: Path | None = typer.Option(
        None,
        "--releases",
        help="RELEASES folder (default: where the last run published, else ./releases).",
    ),
    as_json: bool = typer.Option(False, "--json", help="Print machine-readable JSON."),
) -> None:
    """Per stage: done, pending, stale and failed objects, and the release."""
    from graspdata.config import ConfigError
    from graspdata.runs.lock import lock_holder
    from graspdata.runs.status import last_run, status_json, workdir_status

    if not workdir.is_dir():
        raise fail(f"{workdir}: not a folder", code=2)
    try:
        if as_json:
            typer.echo(json.dumps(status_json(workdir, releases), indent=2))
            return
        statuses = workdir_status(workdir, releases)
    except ConfigError as error:
        raise fail(str(error), code=2) from None
    run = last_run(workdir)
    table = Table(title=f"{workdir}", title_justify="left")
    for column in ("stage", "state", "done", "pending", "stale", "failed", "detail"):
        table.add_column(
            column, justify="left" if column in ("stage", "state", "detail") else "right"
        )
    for s in statuses:
        table.add_row(
            s.stage, s.state, str(s.done), str(s.pending), str(s.stale), str(s.failed), s.detail
        )
    out.print(table)
    if run.path is None:
        out.print("no run log yet", highlight=False)
        return
    holder = lock_holder(workdir)
    verdict = "finished" if run.ended else "did not finish (interrupted or failed)"
    if holder is not None and not run.ended:
        verdict = f"is running ({holder})"
    out.print(f"last run: {run.path.name} {verdict}", highlight=False, soft_wrap=True)
    for stage, failures in run.failed.items():
        for object_id, error in failures.items():
            out.print(f"  {stage} failed for {object_id}: {error}", highlight=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``status`` to the top-level app."""
    app.command("status")(status_command)
