"""The manifest of one Cornell benchmark folder as a typed model.

``<benchmarks>/<name>/manifest.json`` (what ``graspdata cornell build`` writes beside
``tasks.parquet``, and what a Cornell release holds per benchmark) says how its tasks
were made: the rules, the seed, the counts and what was left out. The writer validates
it against this model before writing, the release check reads it through the model, and
``schemas/cornell-benchmark.schema.json`` is generated from it.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from graspdata.release.manifest_model import (
    SEMVER,
    Count,
    Name,
    NonEmpty,
    Sha256,
    _Model,
    parse_model,
)

MANIFEST_KIND = "cornell-benchmark"
MANIFEST_FORMAT_VERSION = "1.1.0"


class TaskFacts(_Model):
    """One task: its place in the stream, its size, and what defines it."""

    index: Count
    name: NonEmpty
    n_images: Count
    n_train: Count
    n_val: Count
    shape: Annotated[str | None, Field(description="Shape benchmark: the task's shape.")] = None
    object_id: Annotated[int | None, Field(description="Object benchmark: z.txt's id.")] = None
    categories: Annotated[
        list[str] | None, Field(description="Object benchmark: the object's categories.")
    ] = None
    min_mean_width_px: Annotated[
        float | None, Field(description="Width benchmarks: the narrowest image score (px).")
    ] = None
    max_mean_width_px: Annotated[
        float | None, Field(description="Width benchmarks: the widest image score (px).")
    ] = None


class BenchmarkCounts(_Model):
    images_in_source: Count
    images_in_tasks: Count
    train: Count
    val: Count
    excluded: Annotated[dict[str, Count], Field(description="Images left out, per reason.")]


class RuleFacts(_Model):
    name: NonEmpty
    text: NonEmpty
    reconstruction: Annotated[bool, Field(description="The paper leaves this rule open.")]


class BenchmarkSource(_Model):
    """The Cornell-format folder the benchmark partitions."""

    root: Annotated[NonEmpty, Field(description="The folder, or its label in a workdir.")]
    label_file: Annotated[str | None, Field(description="z.txt, relative to root if inside.")]
    round_to_pixels: bool
    nan_rectangles_skipped: Count
    images_with_nan_rectangles: list[Count]
    labels_sha256: Annotated[
        Sha256 | None,
        Field(
            description="the tasks' images, hashed: per image (id order) its id, its positive "
            "rectangles' exact corners and NaN count, and for Shape and Object its z.txt object "
            "and category; a reader recomputes it from the source it is given (format 1.1.0)"
        ),
    ] = None


class BenchmarkManifest(_Model):
    """``<name>/manifest.json`` of one Cornell continual-learning benchmark."""

    kind: Literal["cornell-benchmark"]
    format_version: Annotated[str, Field(pattern=SEMVER)]
    benchmark: Name
    seed: Count
    train_fraction: Annotated[float, Field(gt=0, le=1)]
    task_order: list[NonEmpty]
    tasks: list[TaskFacts]
    counts: BenchmarkCounts
    excluded_image_ids: dict[str, list[Count]]
    rules: list[RuleFacts]
    reconstructions: list[NonEmpty]
    notes: dict[str, Any]
    source: BenchmarkSource
    graspdata_version: NonEmpty


def parse_benchmark_manifest(data: Any) -> tuple[BenchmarkManifest | None, list[str]]:
    """The typed benchmark manifest, or None with every way ``data`` breaks the model."""
    return parse_model(BenchmarkManifest, data)
