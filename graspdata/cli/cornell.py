"""``graspdata cornell``: build the Cornell CL benchmarks and look at Cornell images."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import typer
from PIL import Image, ImageDraw
from rich.table import Table

from graspdata.cli.common import State, console, error_text, fail, out
from graspdata.console import styled

if TYPE_CHECKING:  # the heavy modules are imported inside the commands
    from graspdata.cornell.benchmarks import ImageRecord, ShapeMap, SplitBenchmark
    from graspdata.cornell.reader import CornellSource
    from graspdata.cornell.rectangles import GraspRectangle

app = typer.Typer(
    rich_markup_mode=None,
    help="Cornell grasp dataset: continual-learning benchmarks (Shape, Width-5, "
    "Width-10, Object), Cornell-format synthesis and image previews.",
    no_args_is_help=True,
)

# Opening edges (p0-p1, p2-p3) are thin, jaw edges (p1-p2, p3-p0: the plates) thick.
POSITIVE_COLOURS = {"opening": (255, 230, 0), "jaw": (0, 200, 0)}
NEGATIVE_COLOURS = {"opening": (255, 150, 200), "jaw": (220, 0, 0)}
OPENING_LINE_PX = 1
JAW_LINE_PX = 3


@app.command()
def build(
    source: Path = typer.Option(..., "--source", help="Cornell folder (01..10 or flattened)."),
    out_dir: Path = typer.Option(..., "--out", help="Output folder; one sub-folder per benchmark."),
    benchmarks: str = typer.Option(
        "shape,width5,width10,object", "--benchmarks", help="Comma-separated benchmark names."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of the train/validation splits."),
    shape_map: Path | None = typer.Option(
        None, "--shape-map", help="TOML category -> shape file on top of the shipped map."
    ),
    z_file: Path | None = typer.Option(
        None, "--z-file", help="z.txt if it is not in SOURCE or SOURCE/processedData."
    ),
    train_fraction: float = typer.Option(
        0.75, "--train-fraction", help="Train share of each task, in (0, 1]."
    ),
) -> None:
    """Build the benchmarks: OUT/<name>/tasks.parquet and manifest.json."""
    from graspdata.cornell.benchmarks import (
        BENCHMARK_NAMES,
        BenchmarkError,
        collect_images,
        load_shape_map,
    )
    from graspdata.cornell.reader import CornellFormatError, open_cornell

    names = _benchmark_names(benchmarks, BENCHMARK_NAMES)
    if not 0.0 < train_fraction <= 1.0:
        raise fail(f"--train-fraction must be in (0, 1], got {train_fraction}", code=2)
    try:
        cornell = open_cornell(source, label_file=z_file)
        images = collect_images(cornell)
        chosen_map = load_shape_map(shape_map) if "shape" in names else None
    except (CornellFormatError, BenchmarkError) as error:
        raise fail(str(error), code=2) from None
    skipped = sum(cornell.rectangles(i).skipped_nan for i in cornell.image_ids)
    console.print(
        f"{len(cornell.image_ids)} images in {source}"
        + (f"; {skipped} rectangles with NaN corners skipped" if skipped else "")
        + ("" if cornell.labels is not None else "; no z.txt")
    )
    problems = [
        problem
        for name in names
        if (problem := _build_one(name, cornell, images, seed, chosen_map, train_fraction, out_dir))
    ]
    if problems:
        raise fail("; ".join(problems))


def _build_one(
    name: str,
    cornell: CornellSource,
    images: Sequence[ImageRecord],
    seed: int,
    shape_map: ShapeMap | None,
    train_fraction: float,
    out_dir: Path,
) -> str | None:
    """Build and write one benchmark; return a one-line problem instead of raising."""
    from graspdata.cornell.benchmarks import BenchmarkError, build_benchmark, write_benchmark
    from graspdata.cornell.reader import MissingLabelsError

    try:
        result = build_benchmark(name, cornell, seed, shape_map, train_fraction, images)
    except (MissingLabelsError, BenchmarkError) as error:
        console.print(styled(f"{name}: not built", "yellow", f": {error}"), highlight=False)
        return f"{name} needs z.txt" if isinstance(error, MissingLabelsError) else str(error)
    target = write_benchmark(result, cornell, out_dir)
    _print_summary(result, target)
    return None


def _benchmark_names(text: str, known: Sequence[str]) -> list[str]:
    names = [part.strip().lower() for part in text.split(",") if part.strip()]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise fail(f"unknown benchmarks {unknown}; choose from {', '.join(known)}", code=2)
    return list(dict.fromkeys(names))


def _print_summary(result: SplitBenchmark, target: Path) -> None:
    benchmark = result.benchmark
    table = Table(title=f"{benchmark.name} -> {target}", title_justify="left")
    for column in ("task", "name", "images", "train", "val"):
        table.add_column(column, justify="right" if column != "name" else "left")
    for task, split in zip(benchmark.tasks, result.splits, strict=True):
        table.add_row(
            str(task.index),
            task.name,
            str(len(task.image_ids)),
            str(len(split.train)),
            str(len(split.val)),
        )
    out.print(table)
    for reason, ids in benchmark.excluded.items():
        console.print(f"{benchmark.name}: {len(ids)} images left out: {reason}", highlight=False)
    unmapped = benchmark.notes.get("unmapped_categories") or {}
    if unmapped:
        listed = ", ".join(f"{c} ({n})" for c, n in unmapped.items())
        console.print(
            styled(
                f"{benchmark.name}: categories not in the shape map",
                "yellow",
                f" (images left out; add them with --shape-map): {listed}",
            ),
            highlight=False,
        )
    for image_id, problem in (benchmark.notes.get("unreadable_files") or {}).items():
        console.print(
            styled(f"{benchmark.name}: image {image_id} left out", "yellow", f": {problem}"),
            highlight=False,
        )
    for key in ("empty_tasks", "fewer_objects_than_tasks"):
        if key in benchmark.notes:
            note = f": {benchmark.notes[key]}"
            console.print(styled(f"{benchmark.name}: {key}", "yellow", note), highlight=False)


@app.command()
def synth(
    objects: Path = typer.Option(
        ..., "--objects", help="Workdir of the object stage (WORKDIR/objects/objects.parquet)."
    ),
    out_dir: Path = typer.Option(..., "--out", help="Output folder: a Cornell-layout dataset."),
    images: int = typer.Option(
        36, "--images", min=1, max=9900, help="Images to synthesize (ids 0100 on)."
    ),
    seed: int = typer.Option(0, "--seed", min=0, help="Seed of poses, looks and grasps."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace a non-empty --out."),
) -> None:
    """Render the objects on a table top-down (640x480 RGB-D) with antipodal grasps."""
    from graspdata.cornell.synth import SynthesisError, synthesize

    try:
        summary = synthesize(
            objects, out_dir, images, seed, overwrite=overwrite, show_progress=State.show_progress()
        )
    except SynthesisError as error:
        raise fail(str(error), code=2) from None
    except FileExistsError as error:  # the writer's message names its Python argument
        raise fail(str(error).replace("overwrite=True", "--overwrite"), code=2) from None
    manifest = summary.manifest
    used = sum(o["status"] == "used" for o in manifest["objects"])
    out.print(
        f"{out_dir}: {summary.images_written} images of {used} objects in "
        f"{summary.seconds:.1f} s ({summary.images_per_second:.2f} images/s)",
        highlight=False,
    )
    if summary.images_written < summary.images_requested:
        console.print(
            styled(
                f"{summary.images_requested} images requested, {summary.images_written} written",
                "yellow",
            ),
            highlight=False,
        )
    if summary.ungraspable:
        console.print(
            styled("no graspable pose", "yellow", " (left out): " + ", ".join(summary.ungraspable)),
            highlight=False,
        )
    if manifest["categories_without_shape"]:
        console.print(
            "categories the shipped shape map leaves out of the Shape benchmark: "
            + ", ".join(manifest["categories_without_shape"]),
            highlight=False,
        )


@app.command()
def show(
    image_id: str = typer.Argument(..., help="Image id: 100, 0100 or pcd0100."),
    source: Path = typer.Option(..., "--source", help="Cornell folder (01..10 or flattened)."),
    png: Path = typer.Option(..., "--png", help="Where to write the picture."),
    negatives: bool = typer.Option(
        True, "--negatives/--no-negatives", help="Also draw the negative rectangles."
    ),
) -> None:
    """Draw an image with its rectangles (jaws thick, opening edges thin)."""
    from graspdata.cornell.reader import CornellFormatError, open_cornell, parse_image_id

    try:
        number = parse_image_id(image_id)
        cornell = open_cornell(source)
        rgb = cornell.rgb(number)
        positives = cornell.rectangles(number).rectangles
        negative_rects = cornell.rectangles(number, negatives=True).rectangles if negatives else ()
    except (CornellFormatError, KeyError, ValueError) as error:
        raise fail(error_text(error), code=2) from None
    picture = draw_overlay(rgb, positives, negative_rects)
    png.parent.mkdir(parents=True, exist_ok=True)
    picture.save(png)
    label = cornell.label(number)
    about = "" if label is None else f", object {label.object_id} ({label.category})"
    out.print(
        f"{png}: image {number:04d}{about}; {len(positives)} positive (green jaws, yellow "
        f"opening), {len(negative_rects)} negative (red jaws, pink opening)",
        highlight=False,
    )


def draw_overlay(
    rgb: np.ndarray,
    positives: Sequence[GraspRectangle],
    negatives: Sequence[GraspRectangle] = (),
) -> Image.Image:
    """The RGB image with rectangles: jaw edges thick, opening edges thin, by colour."""
    picture = Image.fromarray(np.asarray(rgb, dtype=np.uint8)).convert("RGB")
    draw = ImageDraw.Draw(picture)
    for rectangles, colours in ((negatives, NEGATIVE_COLOURS), (positives, POSITIVE_COLOURS)):
        for rectangle in rectangles:
            corners = [(float(col), float(row)) for row, col in rectangle.points]
            for start, kind in ((0, "opening"), (1, "jaw"), (2, "opening"), (3, "jaw")):
                edge = [corners[start], corners[(start + 1) % 4]]
                width = JAW_LINE_PX if kind == "jaw" else OPENING_LINE_PX
                draw.line(edge, fill=colours[kind], width=width)
    return picture
