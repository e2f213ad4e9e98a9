"""``graspdata evaluate``: generated grasps of any method through the simulate protocol."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from graspdata.cli.common import (
    AddressOption,
    ExecutorOption,
    WorkersOption,
    fail,
    out,
    refuse_release_output,
    run_command,
)


def evaluate_command(
    predictions: list[Path] = typer.Argument(
        ...,
        help="Parquet file(s) or folder(s), .npz or .h5 of generated grasps "
        "(schemas/predictions.schema.json); several are compared as rows of one table.",
    ),
    objects: Path = typer.Option(
        ..., "--objects", help="A release or workdir: the meshes, the hand and the trial protocol."
    ),
    out_dir: Path = typer.Option(
        ...,
        "--out",
        help="Output folder (outcomes.parquet, summary.json, report.md); reused "
        "as a cache, so a rerun simulates nothing twice.",
    ),
    compare: list[Path] = typer.Option(
        [], "--compare", help="More predictions to compare (as further PREDICTIONS)."
    ),
    method: list[str] = typer.Option(
        [], "--method", help="A name per predictions file (default: its method column or name)."
    ),
    squeeze_margin_rad: float = typer.Option(
        0.2, "--squeeze-margin", help="Closing target beyond the generated θ (rad)."
    ),
    penetration: bool = typer.Option(True, "--penetration/--no-penetration"),
    as_json: bool = typer.Option(False, "--json", help="Print summary.json instead."),
    workers: int | None = WorkersOption,
    executor: str = ExecutorOption,
    address: str | None = AddressOption,
) -> None:
    """Run each generated grasp through the MuJoCo protocol; report SR and penetration."""
    from graspdata.config import ConfigError, parse_config
    from graspdata.evaluation.predictions import PredictionsError
    from graspdata.evaluation.source import SourceError
    from graspdata.evaluation.stage import check_inputs
    from graspdata.runs.evaluate import evaluation_stages

    refuse_release_output(out_dir)
    files = [*predictions, *compare]
    for path in (*files, objects):
        if not path.exists():
            raise fail(f"{path}: no such file or folder", code=2)
    section: dict = {
        "predictions": [str(p.resolve()) for p in files],
        "objects": str(objects.resolve()),
        "squeeze_margin_rad": squeeze_margin_rad,
        "penetration": penetration,
    }
    if method:
        section["methods"] = method
    try:
        config = parse_config(
            {"pipeline": {"name": "evaluate", "stages": ["evaluate"]}, "evaluate": section},
            origin="graspdata evaluate",
        )
    except ConfigError as error:
        raise fail(str(error), code=2) from None
    try:
        assert config.evaluate is not None
        check_inputs(config.evaluate, out_dir)  # before the runner makes the output folder
        summary = run_command(
            config,
            out_dir,
            workers,
            executor,
            address,
            stages=evaluation_stages(out_dir),
            data_cards_dir=None,
        )
    except (PredictionsError, SourceError) as error:
        raise fail(str(error), code=2) from None
    report = summary.results["evaluate"]
    if report.failures:
        listed = "; ".join(f"{k}: {v}" for k, v in sorted(report.failures.items())[:3])
        raise fail(
            f"incomplete: evaluate: {len(report.failures)} task(s) failed ({listed}); "
            "no report written; a rerun resumes"
        )
    if as_json:
        out.print(json.dumps(report.summary, indent=2, sort_keys=True))
        return
    out.print(report.table())
    out.print(f"report: {(report.out_dir / 'report.md').resolve()}")


def register(app: typer.Typer) -> None:
    """Add ``graspdata evaluate`` to ``app``."""
    app.command("evaluate")(evaluate_command)
